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
// halves of its work (issue 25 item 4): `full` is the mean of all n
// samples per pixel, `half` the mean of n_half of them, so the other half's
// mean is (n full - n_half half) / (n - n_half) (for the chains, n and n_half
// weigh chains or generations). For independent halves a, b the full mean's
// variance is (a - b)^2 n_a n_b / n^2 in expectation, divided here as relMSE
// divides its squared error, by r^2 + 0.01, with a local stand-in for the
// reference r: the larger of the 9x9 mean less its largest and the smaller
// of the halves' 3x3 means less their largest (neither moves much with a
// firefly in one half, nor with the chains' blotches). -1 when either half is
// empty. Both images width x height, 3 floats per pixel.
double half_image_rel_mse(const std::vector<float>& full, double n, const std::vector<float>& half, double n_half, int width,
                          int height);
// The same inputs in one (RenderStats::halves): empty when there is no estimate.
struct HalfImages {
    std::vector<float> full, half;
    double n = 0, n_half = 0;
    int width = 0, height = 0;
};
double half_image_rel_mse(const HalfImages& h);
// The estimate for the sum of two independent images, each with its own halves (mmlt --hybrid's parts):
// their variances add, and the halves' sums stand in for the sum's halves. An empty one adds its image only.
double summed_half_image_rel_mse(const HalfImages& x, const HalfImages& y);
// What a reference r with per-pixel, per-channel variance var adds to the
// expected relMSE of any independent image measured against it.
double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var);

}  // namespace mlt
