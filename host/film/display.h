// display.h: how linear radiance becomes an 8-bit image (PNG, JPEG, ...):
// exposure, a tone curve, then the sRGB encoding. Linear outputs (EXR, HDR,
// PFM) are written untouched.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace mlt {

struct DisplayTransform {
    double exposure_ev = 0;            // scale by 2^EV before the curve
    std::string tonemap = "clamp";     // clamp | aces | agx
};

// Throws InputError unless the tone curve is known and the exposure finite.
void check_display(const DisplayTransform& d);

// Display-referred value in [0, 1] (before the sRGB encoding) of one linear
// RGB pixel; NaN, infinite and negative inputs are taken as 0.
void tonemap_pixel(const DisplayTransform& d, const float in[3], float out[3]);

// sRGB-encoded 8-bit values of linear RGB pixels (3 per pixel).
std::vector<uint8_t> to_display(const std::vector<float>& rgb, const DisplayTransform& d);

}  // namespace mlt
