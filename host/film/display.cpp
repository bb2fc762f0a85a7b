// display.cpp: exposure and tone curves for 8-bit outputs.
#include "display.h"

#include <algorithm>
#include <cmath>

#include "error.h"

namespace mlt {

void check_display(const DisplayTransform& d) {
    if (d.tonemap != "clamp" && d.tonemap != "aces" && d.tonemap != "agx")
        throw InputError("--tonemap '" + d.tonemap + "': expected clamp, aces or agx");
    if (!std::isfinite(d.exposure_ev) || std::fabs(d.exposure_ev) > 64) throw InputError("--exposure: expected a number of stops in [-64, 64]");
}

static float clean(float x) { return std::isfinite(x) && x > 0 ? x : 0.0f; }

// Narkowicz's 2015 fit of the ACES filmic curve (RRT + sRGB ODT) per channel,
// with his 0.6 input scale so that exposure 0 matches the full transform.
static float aces(float x) {
    x *= 0.6f;
    return std::clamp(x * (2.51f * x + 0.03f) / (x * (2.43f * x + 0.59f) + 0.14f), 0.0f, 1.0f);
}

// AgX (Troy Sobotka's base look) in its common minimal form: an inset into a
// log2 encoding over [-12.47, 4.03] stops around 0.18, a sigmoid (a
// polynomial fit of the default contrast curve), then the outset and a 2.2
// power back to linear display light.
static void agx(const float in[3], float out[3]) {
    static const double inset[3][3] = {{0.842479062253094, 0.0784335999999992, 0.0792237451477643},
                                       {0.0423282422610123, 0.878468636469772, 0.0791661274605434},
                                       {0.0423756549057051, 0.0784336, 0.879142973793104}};
    static const double outset[3][3] = {{1.19687900512017, -0.0980208811401368, -0.0990297440797205},
                                        {-0.0528968517574562, 1.15190312990417, -0.0989611768448433},
                                        {-0.0529716355144438, -0.0980434501171241, 1.15107367264116}};
    const double lo = -12.47393, hi = 4.026069;
    double v[3], w[3];
    for (int r = 0; r < 3; ++r) v[r] = inset[r][0] * in[0] + inset[r][1] * in[1] + inset[r][2] * in[2];
    for (int r = 0; r < 3; ++r) {
        double e = std::clamp(std::log2(std::max(v[r], 1e-10)), lo, hi);
        double x = (e - lo) / (hi - lo), x2 = x * x, x4 = x2 * x2;
        v[r] = 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232;
    }
    for (int r = 0; r < 3; ++r) w[r] = outset[r][0] * v[0] + outset[r][1] * v[1] + outset[r][2] * v[2];
    for (int r = 0; r < 3; ++r) out[r] = (float)std::clamp(std::pow(std::max(w[r], 0.0), 2.2), 0.0, 1.0);
}

void tonemap_pixel(const DisplayTransform& d, const float in[3], float out[3]) {
    float s = (float)std::exp2(d.exposure_ev), x[3];
    for (int c = 0; c < 3; ++c) x[c] = clean(in[c]) * s;
    if (d.tonemap == "agx") {
        agx(x, out);
        return;
    }
    for (int c = 0; c < 3; ++c) out[c] = d.tonemap == "aces" ? aces(x[c]) : std::min(x[c], 1.0f);
}

static float srgb_encode(float c) {
    return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

std::vector<uint8_t> to_display(const std::vector<float>& rgb, const DisplayTransform& d) {
    std::vector<uint8_t> px(rgb.size());
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
        float o[3];
        tonemap_pixel(d, &rgb[i], o);
        for (int c = 0; c < 3; ++c) px[i + c] = (uint8_t)std::lround(srgb_encode(std::clamp(o[c], 0.0f, 1.0f)) * 255.0f);
    }
    return px;
}

}  // namespace mlt
