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
// relMSE of an image estimated without a reference, from two independent
// halves of its samples (issue 25 item 4): `full` is the mean of all n
// samples per pixel, `half` the mean of n_half of them, so the other half's
// mean is (n full - n_half half) / (n - n_half). For independent halves a, b
// the full mean's variance is (a - b)^2 n_a n_b / n^2 in expectation, divided
// here as relMSE divides its squared error, by r^2 + 0.01, with the larger of
// the mean of the image's 3x3 pixels around less their largest and the smaller half's value in
// place of the reference r (the pixel's own value would hold a firefly the
// estimate must see; neither of these moves with a firefly in one half). -1 when either half is
// empty. Both images width x height, 3 floats per pixel.
double half_image_rel_mse(const std::vector<float>& full, double n, const std::vector<float>& half, double n_half, int width,
                          int height);
// What a reference r with per-pixel, per-channel variance var adds to the
// expected relMSE of any independent image measured against it.
double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var);

}  // namespace mlt
