#include "error_log.h"

#include <chrono>

#include "error.h"
#include "film.h"

namespace mlt {

ErrorLog::ErrorLog(const std::string& reference, int width, int height, double interval, const std::string& csv_path)
    : interval_(interval), next_(interval) {
    int w = 0, h = 0;
    ref_ = read_image(reference, &w, &h);
    if (w != width || h != height)
        throw InputError(reference + ": reference is " + std::to_string(w) + "x" + std::to_string(h) +
                         " but the render is " + std::to_string(width) + "x" + std::to_string(height));
    if (!(interval > 0)) throw InputError("--log-every must be positive");
    if (!csv_path.empty()) {
        csv_ = std::fopen(csv_path.c_str(), "w");
        if (!csv_) throw InputError(csv_path + ": cannot write the error log");
        std::fprintf(csv_, "seconds,samples,relmse,rmse,mape,mean_luminance,est_relmse\n");
    }
}

ErrorLog::~ErrorLog() {
    if (csv_) std::fclose(csv_);
}

void ErrorLog::tick(double seconds, unsigned long long samples, const std::function<std::vector<float>()>& image,
                    bool force) {
    if (!force && seconds < next_) return;
    auto t0 = std::chrono::steady_clock::now();
    while (next_ <= seconds) next_ += interval_;
    std::vector<float> img = image();
    if (img.size() != ref_.size()) return;
    ImageError e = image_error(img, ref_);
    char buf[256];
    const double est = estimate_ ? estimate_() : -1.0;
    char est_s[32] = "nan";
    if (est >= 0) std::snprintf(est_s, sizeof est_s, "%.6g", est);
    std::snprintf(buf, sizeof buf, "%.3f,%llu,%.6g,%.6g,%.6g,%.6g,%s", seconds, samples, e.rel_mse, e.rmse, e.mape,
                  e.mean_lum, est_s);
    last_ = buf;
    if (csv_) {
        std::fprintf(csv_, "%s\n", buf);
        std::fflush(csv_);
    }
    spent_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace mlt
