// film.h: the host film (double accumulation of device passes) and image output.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "display.h"

namespace mlt {

struct FilterSpec {
    float radius = 0.5f;       // <= 0.5: box (one pixel)
    float alpha = 2.0f;        // Gaussian falloff exp(-alpha x^2)
    float norm = 1.0f;         // 1 / integral of the 2-D truncated filter
};

struct Film {
    int width = 0, height = 0;
    std::vector<double> sum;   // 3 per pixel: sum of filtered contributions
    double scale = 1.0;        // image = sum * scale (1/spp for PT; b/M for PSSMLT)
    FilterSpec filter;         // the pixel filter the sums were splatted with

    Film() = default;
    Film(int w, int h, const FilterSpec& f = FilterSpec()) : width(w), height(h), sum(3 * (size_t)w * h, 0.0), filter(f) {}
    void add(const std::vector<float>& pass);
    // Linear rgb, 3 floats per pixel. Near the border part of a wide filter
    // falls outside the image, where no samples are drawn: each pixel is
    // divided by the part of its filter inside the image (1 in the interior),
    // so a constant scene gives a constant image.
    std::vector<float> image() const;
    double mean_luminance() const;
};

// Fraction of pixel x's 1-D filter (centre x + 0.5) that lies in [0, n).
double filter_coverage_1d(const FilterSpec& f, int x, int n);

// Writes linear rgb (3 floats per pixel) to `path`; the format follows the
// extension: .exr (half/float linear), .png/.jpg (8-bit sRGB), .hdr, .pfm.
// Throws InputError on an unknown extension or a write failure.
// 8-bit outputs go through `dt` (exposure, tone curve; display.h); linear ones
// are written as they are.
// `meta`: text attributes (name, value) for formats that hold them (EXR, PNG, TIFF, JPEG).
using Metadata = std::vector<std::pair<std::string, std::string>>;
void write_image(const std::string& path, int width, int height, const std::vector<float>& rgb,
                 const DisplayTransform& dt = DisplayTransform(), const Metadata& meta = {});
// By the extension (case aside): .exr, .hdr, .pfm hold linear radiance; .png,
// .jpg, .jpeg, .tif, .tiff, .bmp 8-bit display values.
bool is_linear_image(const std::string& path);
bool is_8bit_image(const std::string& path);
// Throws InputError unless `path` names a format write_image supports.
void check_image_format(const std::string& path);
// Throws InputError unless the folder `path` would be written in exists and is writable.
void check_output_folder(const std::string& path);
// Reads an image as linear rgb (references, environment maps). Integer pixels
// (8-bit PNG, JPEG, ...) are sRGB-decoded unless the file names them linear;
// *decoded_srgb (when given) says whether they were. Throws InputError.
std::vector<float> read_image(const std::string& path, int* width, int* height, bool* decoded_srgb = nullptr);

// "box" or "gaussian"; throws InputError otherwise.
FilterSpec make_filter(const std::string& name);

}  // namespace mlt
