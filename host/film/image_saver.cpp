#include "image_saver.h"

#include <cstdio>
#include <filesystem>

#include "error.h"
#include "film.h"

namespace mlt {

ImageSaver::ImageSaver(std::string path, int width, int height, const DisplayTransform& display, double every)
    : path_(std::move(path)), width_(width), height_(height), display_(display), every_(every), next_(every) {
    std::filesystem::path p(path_);
    // the format follows the extension: keep it, hide the name
    tmp_ = (p.parent_path() / ("." + p.stem().string() + ".saving" + p.extension().string())).string();
}

void ImageSaver::tick(double seconds, const std::function<std::vector<float>()>& image) {
    if (seconds < next_) return;
    next_ = seconds + every_;
    write(image());
}

void ImageSaver::write(const std::vector<float>& rgb) {
    if (rgb.size() != (size_t)width_ * height_ * 3) return;
    write_image(tmp_, width_, height_, rgb, display_);
    std::error_code ec;
    std::filesystem::rename(tmp_, path_, ec);
    if (ec) throw InputError(path_ + ": cannot replace it with the image so far (" + ec.message() + ")");
    ++saves_;
}

}  // namespace mlt
