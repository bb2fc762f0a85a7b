#include "metrics.h"

#include <cmath>

#include "error.h"

namespace mlt {

double mean_luminance(const std::vector<float>& rgb) {
    double l = 0;
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) l += luminance(&rgb[i]);
    return rgb.empty() ? 0.0 : l / (rgb.size() / 3);
}

ImageError image_error(const std::vector<float>& x, const std::vector<float>& r) {
    if (x.size() != r.size()) throw InputError("image and reference differ in size");
    ImageError e;
    double rel = 0, se = 0, ape = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        double d = (double)x[i] - r[i];
        rel += d * d / ((double)r[i] * r[i] + 0.01);
        se += d * d;
        ape += std::fabs(d) / (std::fabs((double)r[i]) + 0.01);
    }
    double n = x.empty() ? 1.0 : (double)x.size();
    e.rel_mse = rel / n;
    e.rmse = std::sqrt(se / n);
    e.mape = ape / n;
    e.mean_lum = mean_luminance(x);
    e.ref_mean_lum = mean_luminance(r);
    return e;
}

double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var) {
    if (r.size() != var.size()) throw InputError("reference and its variance differ in size");
    // relMSE's expectation against the true image: the mean of var / (r^2 + 0.01).
    double e = 0;
    for (size_t i = 0; i < r.size(); ++i) e += var[i] / ((double)r[i] * r[i] + 0.01);
    return r.empty() ? 0.0 : e / r.size();
}

}  // namespace mlt
