// error_log.h: error against run time. During a render, every `interval`
// seconds, the current image is compared with a reference and one CSV row is
// written: elapsed seconds, samples (or mutations), relMSE, RMSE, MAPE, mean
// luminance.
#pragma once
#include <cstdio>
#include <functional>
#include <string>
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
    const std::string& last_line() const { return last_; }
    double seconds_spent() const { return spent_; }  // time taken by the logging itself

private:
    std::vector<float> ref_;
    double interval_, next_;
    std::FILE* csv_ = nullptr;
    std::string last_;
    double spent_ = 0;
};

}  // namespace mlt
