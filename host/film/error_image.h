// error_image.h: where an image differs from its reference, as a picture
// (`mlt compare --diff`), and the crop `compare --crop` measures in.
#pragma once
#include <string>
#include <vector>

namespace mlt {

// Per-pixel relative error: the square root of the pixel's mean over its
// channels of (x - r)^2 / (r^2 + 0.01), the terms relMSE averages (metrics.h),
// so the mean of the squares of this map is the image's relMSE. NaN where x or
// r is not finite. x and r: linear rgb, 3 floats per pixel, same size.
std::vector<float> relative_error_map(const std::vector<float>& x, const std::vector<float>& r);

// The colour (sRGB-encoded, 0-255) of t in [0, 1] on the ramp: dark blue
// through teal and green to yellow, lightness rising with t (matplotlib's
// viridis at nine points, interpolated).
void error_ramp(float t, unsigned char out[3]);

struct ErrorImageScale {
    double lo = 1e-3, hi = 1.0;  // the ramp's ends: errors at or below lo are its first colour, at or above hi its last
};

// Writes `err` (w x h, from relative_error_map) as an 8-bit image: log10 of
// each pixel's error placed between log10(lo) and log10(hi) on the ramp,
// non-finite errors magenta, and below the picture a bar of the ramp with a
// white tick at each power of ten. The scale is in the file's
// ImageDescription too. Throws InputError when it cannot be written.
void write_error_image(const std::string& path, int w, int h, const std::vector<float>& err, const ErrorImageScale& s);

// The rectangle [x, x + cw) x [y, y + ch) of a w-wide rgb image (3 floats per pixel).
std::vector<float> crop_rgb(const std::vector<float>& rgb, int w, int x, int y, int cw, int ch);

}  // namespace mlt
