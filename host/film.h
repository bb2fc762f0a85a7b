// film.h: the host film (double accumulation of device passes) and image output.
#pragma once
#include <string>
#include <vector>

namespace mlt {

struct Film {
    int width = 0, height = 0;
    std::vector<double> sum;   // 3 per pixel: sum of filtered contributions
    double scale = 1.0;        // image = sum * scale (1/spp for PT; b/M for PSSMLT)

    Film() = default;
    Film(int w, int h) : width(w), height(h), sum(3 * (size_t)w * h, 0.0) {}
    void add(const std::vector<float>& pass);
    std::vector<float> image() const;         // linear rgb, 3 floats per pixel
    double mean_luminance() const;
};

// Writes linear rgb (3 floats per pixel) to `path`; the format follows the
// extension: .exr (half/float linear), .png/.jpg (8-bit sRGB), .hdr, .pfm.
// Throws InputError on an unknown extension or a write failure.
void write_image(const std::string& path, int width, int height, const std::vector<float>& rgb);
// Throws InputError unless `path` names a format write_image supports.
void check_image_format(const std::string& path);
// Reads an image as linear rgb (for references). Throws InputError.
std::vector<float> read_image(const std::string& path, int* width, int* height);

struct FilterSpec {
    float radius = 0.5f;       // <= 0.5: box (one pixel)
    float alpha = 2.0f;        // Gaussian falloff exp(-alpha x^2)
    float norm = 1.0f;         // 1 / integral of the 2-D truncated filter
};
// "box" or "gaussian"; throws InputError otherwise.
FilterSpec make_filter(const std::string& name);

}  // namespace mlt
