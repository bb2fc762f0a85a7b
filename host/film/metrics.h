// metrics.h: image error against a reference (DESIGN.md "Measuring").
#pragma once
#include <vector>

namespace mlt {

struct ImageError {
    double rel_mse = 0;   // mean over pixels and channels of (x - r)^2 / (r^2 + 0.01)
    double rmse = 0;      // sqrt of the mean squared error
    double mape = 0;      // mean of |x - r| / (|r| + 0.01)
    double mean_lum = 0, ref_mean_lum = 0;
};

// x and r: linear rgb, 3 floats per pixel, same size.
ImageError image_error(const std::vector<float>& x, const std::vector<float>& r);
double mean_luminance(const std::vector<float>& rgb);
// Rec. 709 luminance of one rgb triple.
template <class T>
inline double luminance(const T* rgb) {
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}
// What a reference r with per-pixel, per-channel variance var adds to the
// expected relMSE of any independent image measured against it.
double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var);

}  // namespace mlt
