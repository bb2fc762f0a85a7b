#include "error_image.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "error.h"

namespace mlt {

std::vector<float> relative_error_map(const std::vector<float>& x, const std::vector<float>& r) {
    const size_t n = std::min(x.size(), r.size()) / 3;
    std::vector<float> e(n);
    for (size_t i = 0; i < n; ++i) {
        double s = 0;
        for (int c = 0; c < 3; ++c) {
            const double d = (double)x[3 * i + c] - r[3 * i + c], rr = r[3 * i + c];
            s += d * d / (rr * rr + 0.01);
        }
        e[i] = std::isfinite(s) ? (float)std::sqrt(s / 3.0) : NAN;
    }
    return e;
}

void error_ramp(float t, unsigned char out[3]) {
    // viridis at t = 0, 1/8, ..., 1 (sRGB-encoded)
    static const unsigned char k[9][3] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},  {44, 114, 142}, {33, 144, 140},
                                          {39, 173, 129}, {93, 200, 99},  {170, 220, 50}, {253, 231, 37}};
    t = std::clamp(std::isfinite(t) ? t : 0.0f, 0.0f, 1.0f) * 8.0f;
    const int i = std::min((int)t, 7);
    const float f = t - (float)i;
    for (int c = 0; c < 3; ++c) out[c] = (unsigned char)std::lround(k[i][c] + f * (k[i + 1][c] - k[i][c]));
}

void write_error_image(const std::string& path, int w, int h, const std::vector<float>& err, const ErrorImageScale& s) {
    const double l0 = std::log10(s.lo), l1 = std::log10(s.hi);
    const int bar = std::max(6, h / 12), gap = std::max(1, bar / 4), H = h + gap + bar;
    std::vector<unsigned char> px((size_t)w * H * 3, 0);
    auto put = [&](int x, int y, const unsigned char c[3]) { std::copy(c, c + 3, &px[3 * ((size_t)y * w + x)]); };
    const unsigned char magenta[3] = {255, 0, 255}, white[3] = {255, 255, 255};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float e = err[(size_t)y * w + x];
            unsigned char c[3];
            if (!std::isfinite(e)) std::copy(magenta, magenta + 3, c);
            else error_ramp(e > 0 ? (float)((std::log10((double)e) - l0) / (l1 - l0)) : 0.0f, c);
            put(x, y, c);
        }
    // The bar: column x is the error at the left edge plus x's share of the decades.
    for (int x = 0; x < w; ++x) {
        unsigned char c[3];
        error_ramp(w > 1 ? (float)x / (float)(w - 1) : 0.0f, c);
        for (int y = h + gap; y < H; ++y) put(x, y, c);
    }
    for (int d = (int)std::ceil(l0 - 1e-9); d <= (int)std::floor(l1 + 1e-9); ++d) {
        const int x = w > 1 ? (int)std::lround((d - l0) / (l1 - l0) * (w - 1)) : 0;
        for (int y = h + gap; y < h + gap + std::max(2, bar / 2); ++y) put(std::clamp(x, 0, w - 1), y, white);
    }
    auto out = OIIO::ImageOutput::create(path);
    if (!out) throw InputError(path + ": OpenImageIO cannot write this format (" + OIIO::geterror() + ")");
    OIIO::ImageSpec spec(w, H, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    char desc[256];
    std::snprintf(desc, sizeof desc,
                  "mlt compare --diff: per-pixel relative error sqrt(mean over channels of (x - r)^2 / (r^2 + 0.01)), "
                  "log scale from %g (dark blue) to %g (yellow), a white tick per power of ten on the bar below, "
                  "magenta where not finite",
                  s.lo, s.hi);
    spec.attribute("ImageDescription", desc);
    if (!out->open(path, spec)) throw InputError(path + ": cannot open for writing: " + out->geterror());
    if (!out->write_image(OIIO::TypeDesc::UINT8, px.data())) throw InputError(path + ": write failed: " + out->geterror());
    out->close();
}

std::vector<float> crop_rgb(const std::vector<float>& rgb, int w, int x, int y, int cw, int ch) {
    std::vector<float> out((size_t)cw * ch * 3);
    for (int j = 0; j < ch; ++j)
        std::copy_n(rgb.begin() + 3 * ((ptrdiff_t)(y + j) * w + x), 3 * (size_t)cw, out.begin() + 3 * (ptrdiff_t)j * cw);
    return out;
}

}  // namespace mlt
