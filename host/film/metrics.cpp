#include "metrics.h"

#include <algorithm>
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

double half_image_rel_mse(const std::vector<float>& full, double n, const std::vector<float>& half, double n_half, int width,
                          int height) {
    const double nb = n - n_half;
    if (!(n_half > 0) || !(nb > 0) || full.size() != half.size() || full.size() != (size_t)width * height * 3 || full.empty())
        return -1;
    const double w = n_half * nb / (n * n);
    double e = 0;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 3; ++c) {
                const size_t i = 3 * ((size_t)y * width + x) + c;
                // the reference's stand-in: the mean of the 3x3 pixels around (fewer at the border) less their
                // largest, which a firefly in this pixel does not move (a median sits below the mean where the
                // noise is skewed: it made the estimate 1.30x the truth on the door's pt, 1.38x on the
                // caustic's bdpt, against 1.06x and 0.96x this way; docs/usage.md)
                int k = 0;
                double sum = 0, top = -INFINITY;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int xx = x + dx, yy = y + dy;
                        if (xx >= 0 && yy >= 0 && xx < width && yy < height) {
                            const double v = full[3 * ((size_t)yy * width + xx) + c];
                            sum += v;
                            top = std::max(top, v);
                            ++k;
                        }
                    }
                const double trimmed = k > 1 ? (sum - top) / (k - 1) : sum;
                const double m = full[i], a = half[i], b = (n * m - n_half * a) / nb;
                // ... or the smaller half where both halves see more (a highlight smaller than 3x3 pixels:
                // the light seen through glass), which a firefly in one half does not move either
                const double r = std::max(trimmed, std::min(a, b));
                e += w * (a - b) * (a - b) / (r * r + 0.01);
            }
    return e / full.size();
}

double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var) {
    if (r.size() != var.size()) throw InputError("reference and its variance differ in size");
    // relMSE's expectation against the true image: the mean of var / (r^2 + 0.01).
    double e = 0;
    for (size_t i = 0; i < r.size(); ++i) e += var[i] / ((double)r[i] * r[i] + 0.01);
    return r.empty() ? 0.0 : e / r.size();
}

}  // namespace mlt
