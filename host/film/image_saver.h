// image_saver.h: --save-every S, the image so far written to the output file
// every S seconds while a render runs (issue 25). Each write goes to a hidden
// file beside the output with the same extension and is renamed over it, so a
// viewer never reads half a file.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "display.h"

namespace mlt {

class ImageSaver {
public:
    ImageSaver(std::string path, int width, int height, const DisplayTransform& display, double every);
    // From the render loop: writes `image()` when `every` seconds have passed since the last write.
    void tick(double seconds, const std::function<std::vector<float>()>& image);
    // Writes now (under MPI: the merged image, at rank 0).
    void write(const std::vector<float>& rgb);
    double every() const { return every_; }
    int saves() const { return saves_; }

private:
    std::string path_, tmp_;
    int width_, height_;
    DisplayTransform display_;
    double every_, next_;
    int saves_ = 0;
};

}  // namespace mlt
