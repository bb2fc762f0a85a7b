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

namespace {

// Channel c's plane of the mean of the pixels within `radius` of each pixel (a square, clipped at the border)
// less their largest: sums and maxima by separable passes. Floats, one channel at a time: the estimate runs
// once a second beside the render, and in doubles over all three channels it held ~1.8 GB at 4K.
std::vector<float> trimmed_local_mean(const std::vector<float>& img, int c, int width, int height, int radius) {
    const size_t n = (size_t)width * height;
    std::vector<float> hs(n), hm(n), out(n);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            float s = 0, m = -INFINITY;
            for (int xx = std::max(0, x - radius); xx <= std::min(width - 1, x + radius); ++xx) {
                const float v = img[3 * ((size_t)y * width + xx) + c];
                s += v;
                m = std::max(m, v);
            }
            hs[(size_t)y * width + x] = s;
            hm[(size_t)y * width + x] = m;
        }
    for (int y = 0; y < height; ++y) {
        const int y0 = std::max(0, y - radius), y1 = std::min(height - 1, y + radius);
        for (int x = 0; x < width; ++x) {
            const int k = (y1 - y0 + 1) * (std::min(width - 1, x + radius) - std::max(0, x - radius) + 1);
            float s = 0, m = -INFINITY;
            for (int yy = y0; yy <= y1; ++yy) {
                const size_t j = (size_t)yy * width + x;
                s += hs[j];
                m = std::max(m, hm[j]);
            }
            out[(size_t)y * width + x] = k > 1 ? (s - m) / (float)(k - 1) : s;
        }
    }
    return out;
}

// The estimate from the full image m, its per-channel variance var and two independent half-images a, b
// (each an estimate of m on its own), all interleaved RGB.
double estimate_from(const std::vector<float>& m, const std::vector<float>& var, const std::vector<float>& a,
                     const std::vector<float>& b, int width, int height) {
    // The reference's stand-in (docs/usage.md has the figures that chose it): the mean of the 9x9 pixels
    // around less their largest, which neither a firefly nor the chains' spatially correlated blotches move
    // much (the 3x3 one made the door's erpt and mlt estimates 0.6x the truth); or, where larger, the
    // smaller of the two halves' own 3x3 means less their largest: a highlight smaller than the window
    // (a caustic's focus, the light seen through glass) that both halves see.
    double e = 0;
    for (int c = 0; c < 3; ++c) {
        const std::vector<float> wide = trimmed_local_mean(m, c, width, height, 4);
        const std::vector<float> ta = trimmed_local_mean(a, c, width, height, 1), tb = trimmed_local_mean(b, c, width, height, 1);
        for (size_t i = 0; i < wide.size(); ++i) {
            const double r = std::max(wide[i], std::min(ta[i], tb[i]));
            e += (double)var[3 * i + c] / (r * r + 0.01);
        }
    }
    const double out = e / (double)m.size();
    return std::isfinite(out) ? out : -1;  // a non-finite pixel: no estimate
}

bool usable(const HalfImages& h) {
    return h.n_half > 0 && h.n > h.n_half && !h.full.empty() && h.full.size() == h.half.size() &&
           h.full.size() == (size_t)h.width * h.height * 3;
}

// The other half's image, (n full - n_half half) / (n - n_half), and the full mean's per-channel variance,
// (a - b)^2 n_a n_b / n^2 in expectation for independent halves a, b.
void split(const HalfImages& h, std::vector<float>& b, std::vector<float>& var) {
    const double nb = h.n - h.n_half, w = h.n_half * nb / (h.n * h.n);
    b.resize(h.full.size());
    var.resize(h.full.size());
    for (size_t i = 0; i < h.full.size(); ++i) {
        const double a = h.half[i], bi = (h.n * (double)h.full[i] - h.n_half * a) / nb;
        b[i] = (float)bi;
        var[i] = (float)(w * (a - bi) * (a - bi));
    }
}

}  // namespace

double half_image_rel_mse(const HalfImages& h) {
    if (!usable(h)) return -1;
    std::vector<float> b, var;
    split(h, b, var);
    return estimate_from(h.full, var, h.half, b, h.width, h.height);
}

double half_image_rel_mse(const std::vector<float>& full, double n, const std::vector<float>& half, double n_half, int width,
                          int height) {
    return half_image_rel_mse(HalfImages{full, half, n, n_half, width, height});
}

double summed_half_image_rel_mse(const HalfImages& x, const HalfImages& y) {
    const bool ux = usable(x), uy = usable(y);
    if (!ux && !uy) return -1;
    const HalfImages& any = ux ? x : y;
    const size_t count = any.full.size();
    std::vector<float> m(count, 0.0f), a(count, 0.0f), b(count, 0.0f), var(count, 0.0f);
    for (const HalfImages* p : {&x, &y}) {
        if (p->full.size() != count) {
            if (!p->full.empty()) return -1;
            continue;  // no image: nothing to add
        }
        std::vector<float> pb, pv;
        const bool halves = usable(*p);
        if (halves) split(*p, pb, pv);
        for (size_t i = 0; i < count; ++i) {
            m[i] += p->full[i];
            if (halves) {
                a[i] += p->half[i];
                b[i] += pb[i];
                var[i] += pv[i];
            } else {  // no halves: its image in both, no variance seen
                a[i] += p->full[i];
                b[i] += p->full[i];
            }
        }
    }
    return estimate_from(m, var, a, b, any.width, any.height);
}

double reference_rel_mse(const std::vector<float>& r, const std::vector<float>& var) {
    if (r.size() != var.size()) throw InputError("reference and its variance differ in size");
    // relMSE's expectation against the true image: the mean of var / (r^2 + 0.01).
    double e = 0;
    for (size_t i = 0; i < r.size(); ++i) e += var[i] / ((double)r[i] * r[i] + 0.01);
    return r.empty() ? 0.0 : e / r.size();
}

}  // namespace mlt
