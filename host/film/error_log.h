// error_log.h: error against run time. During a render, every `interval`
// seconds, the current image is compared with a reference and one CSV row is
// written: elapsed seconds, samples (or mutations), relMSE, RMSE, MAPE, mean
// luminance, and the renderer's own estimate of relMSE without the reference
// (pt and bdpt: from two half-images; nan where there is none).
#pragma once
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "metrics.h"

namespace mlt {

class ErrorLog {
public:
    // Throws InputError if the reference cannot be read or has another size.
    ErrorLog(const std::string& reference, int width, int height, double interval, const std::string& csv_path);
    ~ErrorLog();
    ErrorLog(const ErrorLog&) = delete;
    ErrorLog& operator=(const ErrorLog&) = delete;

    // Called often by the render loop; logs when an interval has passed (or if
    // `force`). `image` is only called then.
    void tick(double seconds, unsigned long long samples, const std::function<std::vector<float>()>& image,
              bool force = false);
    // The reference-free estimate of relMSE (half_image_rel_mse; negative: none) for the rows' last column.
    void set_estimate(std::function<double()> f) { estimate_ = std::move(f); }
    const std::string& last_line() const { return last_; }
    double seconds_spent() const { return spent_; }  // time taken by the logging itself

private:
    std::vector<float> ref_;
    double interval_, next_;
    std::FILE* csv_ = nullptr;
    std::string last_;
    std::function<double()> estimate_;
    double spent_ = 0;
};

}  // namespace mlt
