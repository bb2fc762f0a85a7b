// display_test.cpp: exposure and tone curves of 8-bit outputs (host/film/display.h).
#include <gtest/gtest.h>

#include <cmath>

#include "common.h"
#include "display.h"
#include "error.h"

using namespace mlt;

namespace {
uint8_t grey_level(const DisplayTransform& d, float v) { return to_display({v, v, v}, d)[0]; }
}  // namespace

TEST(Display, ClampIsTheSrgbEncodingAndExposureScales) {
    DisplayTransform d;
    // sRGB (IEC 61966-2-1): 0.5 -> 0.7354 -> 188; 0.001 -> 12.92 x 0.001 -> 3.
    EXPECT_EQ(grey_level(d, 0.0f), 0);
    EXPECT_EQ(grey_level(d, 0.001f), 3);
    EXPECT_EQ(grey_level(d, 0.5f), 188);
    EXPECT_EQ(grey_level(d, 1.0f), 255);
    EXPECT_EQ(grey_level(d, 7.0f), 255);
    d.exposure_ev = 1;
    EXPECT_EQ(grey_level(d, 0.25f), 188) << "+1 EV doubles";
    d.exposure_ev = -2;
    EXPECT_EQ(grey_level(d, 2.0f), 188) << "-2 EV quarters";
}

TEST(Display, FilmicCurvesAreMonotoneAndKeepHighlights) {
    for (const char* tm : {"aces", "agx"}) {
        DisplayTransform d;
        d.tonemap = tm;
        int prev = -1;
        for (double v = 1e-5; v < 1e5; v *= 1.1) {
            int l = grey_level(d, (float)v);
            EXPECT_GE(l, prev) << tm << " at " << v;
            prev = l;
        }
        EXPECT_LE(grey_level(d, 0.0f), 1) << tm;
        EXPECT_GE(grey_level(d, 1e4f), 250) << tm << ": highlights reach white";
        // 16x over-exposure of mid grey is not yet white: the curve compresses.
        EXPECT_LT(grey_level(d, 0.18f * 16), 250) << tm;
        int mid = grey_level(d, 0.18f);
        EXPECT_GT(mid, 80) << tm;
        EXPECT_LT(mid, 170) << tm;
        // Grey stays grey (AgX's inset rows sum to 1 within 1.4e-4: one level at
        // most); bad values are black, never NaN bytes.
        auto px = to_display({0.3f, 0.3f, 0.3f, NAN, -1.0f, INFINITY}, d);
        EXPECT_NEAR(px[0], px[1], 1);
        EXPECT_NEAR(px[1], px[2], 1);
        EXPECT_LE(px[3], 1);
        EXPECT_LE(px[4], 1);
        EXPECT_LE(px[5], 1);
    }
}

TEST(Display, UnknownCurveIsAnError) {
    DisplayTransform d;
    d.tonemap = "reinhardt";
    EXPECT_THROW(check_display(d), InputError);
    d.tonemap = "agx";
    d.exposure_ev = NAN;
    EXPECT_THROW(check_display(d), InputError);
}

// EXR stays linear: --exposure and --tonemap change PNGs only, and with a
// linear output they are refused (one line, exit 2) rather than dropped.
TEST(Display, LinearOutputsAreUntouched) {
    mlt_test::ensure_tmp_dir();
    std::string a = mlt_test::tmp_path("display_a.exr"), b = mlt_test::tmp_path("display_b.exr");
    std::string pa = mlt_test::tmp_path("display_a.png"), pb = mlt_test::tmp_path("display_b.png");
    std::string scene = mlt_test::scene_path("cornell.gltf"), common = " --width 16 --height 16 --spp 4 --quiet --seed 3 -o ";
    int rc = 0;
    for (const char* opt : {" --exposure 3", " --tonemap agx"}) {
        std::string out = mlt_test::run_mlt("render " + scene + common + b + opt, &rc);
        EXPECT_EQ(WEXITSTATUS(rc), 2) << opt << ": " << out;
        EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    }
    mlt_test::run_mlt("render " + scene + common + pa, &rc);
    ASSERT_EQ(rc, 0);
    mlt_test::run_mlt("render " + scene + common + pb + " --exposure 3 --tonemap agx", &rc);
    ASSERT_EQ(rc, 0);
    int w, h;
    EXPECT_NE(read_image(pa, &w, &h), read_image(pb, &w, &h));
    std::string out = mlt_test::run_mlt("render " + scene + common + pa + " --tonemap bogus", &rc);
    EXPECT_NE(rc, 0);
    EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    EXPECT_NE(out.find("--tonemap 'bogus'"), std::string::npos) << out;
}
