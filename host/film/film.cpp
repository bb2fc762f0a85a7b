#include "film.h"

#include <OpenImageIO/imageio.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "error.h"
#include "metrics.h"

namespace mlt {

void Film::add(const std::vector<float>& pass) {
    for (size_t i = 0; i < sum.size() && i < pass.size(); ++i) sum[i] += pass[i];
}

// Integral of max(0, exp(-a s^2) - exp(-a r^2)) over s in [s0, s1] within [-r, r].
static double filter_integral_1d(const FilterSpec& f, double s0, double s1) {
    double r = f.radius, a = f.alpha;
    s0 = std::max(s0, -r);
    s1 = std::min(s1, r);
    if (s1 <= s0) return 0.0;
    return 0.5 * std::sqrt(M_PI / a) * (std::erf(std::sqrt(a) * s1) - std::erf(std::sqrt(a) * s0)) -
           std::exp(-a * r * r) * (s1 - s0);
}

double filter_coverage_1d(const FilterSpec& f, int x, int n) {
    if (f.radius <= 0.5f) return 1.0;
    double c = x + 0.5;
    return filter_integral_1d(f, -c, n - c) / filter_integral_1d(f, -f.radius, f.radius);
}

std::vector<float> Film::image() const {
    std::vector<float> out(sum.size());
    std::vector<double> cx(width), cy(height);
    for (int x = 0; x < width; ++x) cx[x] = filter_coverage_1d(filter, x, width);
    for (int y = 0; y < height; ++y) cy[y] = filter_coverage_1d(filter, y, height);
    for (size_t i = 0; i < sum.size(); ++i) {
        size_t pix = i / 3;
        double cov = width > 0 ? cx[pix % width] * cy[pix / width] : 1.0;
        out[i] = (float)(sum[i] * scale / cov);
    }
    return out;
}

double Film::mean_luminance() const { return ::mlt::mean_luminance(image()); }

static std::string lower_ext(const std::string& path) {
    auto dot = path.rfind('.');
    std::string e = dot == std::string::npos ? "" : path.substr(dot + 1);
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return e;
}

static bool is_hdr_ext(const std::string& e) { return e == "exr" || e == "hdr" || e == "pfm"; }
static bool is_ldr_ext(const std::string& e) {
    return e == "png" || e == "jpg" || e == "jpeg" || e == "tif" || e == "tiff" || e == "bmp";
}

bool is_linear_image(const std::string& path) { return is_hdr_ext(lower_ext(path)); }
bool is_8bit_image(const std::string& path) { return is_ldr_ext(lower_ext(path)); }

void check_image_format(const std::string& path) {
    std::string ext = lower_ext(path);
    if (!is_hdr_ext(ext) && !is_ldr_ext(ext))
        throw InputError(path + ": unknown image format '." + ext + "' (use .exr, .png, .jpg, .hdr, .pfm)");
    // The writer and the folder are checked too, so a render is never lost at the end.
    if (ext != "pfm" && !OIIO::ImageOutput::create(path))
        throw InputError(path + ": this OpenImageIO build has no writer for '." + ext + "'");
    check_output_folder(path);
}

void check_output_folder(const std::string& path) {
    auto slash = path.rfind('/');
    std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
    struct stat st {};
    if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw InputError(path + ": folder '" + dir + "' does not exist");
    if (access(dir.c_str(), W_OK) != 0) throw InputError(path + ": folder '" + dir + "' is not writable");
}

// Portable float map: "PF", size, -1 (little-endian), rows bottom to top.
static void write_pfm(const std::string& path, int width, int height, const std::vector<float>& rgb) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw InputError(path + ": cannot open for writing");
    std::fprintf(f, "PF\n%d %d\n-1.0\n", width, height);
    bool ok = true;
    for (int y = height - 1; y >= 0; --y) ok &= std::fwrite(&rgb[(size_t)3 * y * width], sizeof(float), (size_t)3 * width, f) == (size_t)3 * width;
    ok &= std::fclose(f) == 0;
    if (!ok) throw InputError(path + ": write failed");
}

void write_image(const std::string& path, int width, int height, const std::vector<float>& rgb, const DisplayTransform& dt,
                 const Metadata& meta) {
    check_image_format(path);
    if (lower_ext(path) == "pfm") return write_pfm(path, width, height, rgb);
    bool hdr = is_hdr_ext(lower_ext(path));
    auto out = OIIO::ImageOutput::create(path);
    if (!out) throw InputError(path + ": OpenImageIO cannot write this format: " + OIIO::geterror());
    if (hdr) {
        OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
        for (const auto& [k, v] : meta) spec.attribute(k, v);
        if (!out->open(path, spec)) throw InputError(path + ": cannot open for writing: " + out->geterror());
        if (!out->write_image(OIIO::TypeDesc::FLOAT, rgb.data())) throw InputError(path + ": write failed: " + out->geterror());
    } else {
        std::vector<uint8_t> px = to_display(rgb, dt);
        OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
        spec.attribute("oiio:ColorSpace", "sRGB");
        for (const auto& [k, v] : meta) spec.attribute(k, v);
        if (!out->open(path, spec)) throw InputError(path + ": cannot open for writing: " + out->geterror());
        if (!out->write_image(OIIO::TypeDesc::UINT8, px.data())) throw InputError(path + ": write failed: " + out->geterror());
    }
    out->close();
}

// The sRGB transfer function's inverse (IEC 61966-2-1).
static float srgb_decode(float v) { return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f); }

std::vector<float> read_image(const std::string& path, int* width, int* height, bool* decoded_srgb) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw InputError(path + ": cannot read image: " + OIIO::geterror());
    const auto& spec = in->spec();
    *width = spec.width;
    *height = spec.height;
    int nc = spec.nchannels;
    // Integer pixels (PNG, JPEG, 8/16-bit TIFF) hold display-encoded values unless the file says they are linear.
    const std::string cs = spec.get_string_attribute("oiio:ColorSpace");
    const bool linear_named = cs == "Linear" || cs == "linear" || cs == "scene_linear" || cs == "lin_srgb";
    const bool srgb = !spec.format.is_floating_point() && !linear_named;
    if (decoded_srgb) *decoded_srgb = srgb;
    std::vector<float> all((size_t)spec.width * spec.height * nc);
    if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, all.data())) throw InputError(path + ": read failed: " + in->geterror());
    std::vector<float> rgb((size_t)spec.width * spec.height * 3);
    for (size_t i = 0; i < (size_t)spec.width * spec.height; ++i)
        for (int c = 0; c < 3; ++c) {
            float v = all[i * nc + (nc <= 2 ? 0 : c)];  // grey (+ alpha): the grey in every channel
            rgb[3 * i + c] = srgb ? srgb_decode(v) : v;
        }
    return rgb;
}

FilterSpec make_filter(const std::string& name) {
    FilterSpec f;
    if (name == "box") return f;
    if (name != "gaussian") throw InputError("--filter '" + name + "': expected box or gaussian");
    f.radius = 1.5f;
    f.alpha = 2.0f;
    // 1-D integral of max(0, exp(-a x^2) - exp(-a r^2)) over [-r, r], squared for 2-D.
    double a = f.alpha, r = f.radius;
    double i1 = std::sqrt(M_PI / a) * std::erf(std::sqrt(a) * r) - 2.0 * r * std::exp(-a * r * r);
    f.norm = (float)(1.0 / (i1 * i1));
    return f;
}

}  // namespace mlt
