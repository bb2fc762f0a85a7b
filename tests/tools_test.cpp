// Measuring: the error log written during a render, `mlt compare`,
// `mlt reference` and `mlt bench` (a smoke run: it must finish and report every
// figure; its numbers are checked by people, not by tests).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include <OpenImageIO/imageio.h>
#include <cmath>
#include <random>
#include <regex>

#include "common.h"
#include "error_image.h"
#include "error_log.h"
#include "film.h"
#include "metrics.h"
#include "render.h"

using namespace mlt;

namespace {


TEST(ErrorLog, RowsAgainstReference) {
    mlt_test::ensure_tmp_dir();
    std::string ref = mlt_test::tmp_path("log_ref.exr"), csv = mlt_test::tmp_path("log.csv");
    write_image(ref, 2, 1, {1, 1, 1, 0, 0, 0});
    {
        ErrorLog log(ref, 2, 1, 0.5, csv);
        log.tick(0.1, 10, [] { return std::vector<float>{1, 1, 1, 0, 0, 0}; });  // before the first interval: no row
        log.tick(0.6, 20, [] { return std::vector<float>{2, 2, 2, 0, 0, 0}; });
        EXPECT_NE(log.last_line().find("0.6"), std::string::npos);
    }
    std::ifstream f(csv);
    std::string header, row, extra;
    std::getline(f, header);
    std::getline(f, row);
    EXPECT_EQ(header, "seconds,samples,relmse,rmse,mape,mean_luminance,est_relmse");
    EXPECT_EQ(row.substr(row.size() - 4), ",nan") << "no estimate was given: " << row;
    EXPECT_FALSE(std::getline(f, extra)) << "one row expected";
    // Pixel 0 is off by 1 in each channel: relMSE = (3 * 1 / 1.01) / 6.
    double s, rel, rmse, mape, lum;
    unsigned long long n;
    ASSERT_EQ(std::sscanf(row.c_str(), "%lf,%llu,%lf,%lf,%lf,%lf", &s, &n, &rel, &rmse, &mape, &lum), 6);
    EXPECT_EQ(n, 20u);
    EXPECT_NEAR(rel, 3.0 / 1.01 / 6.0, 1e-5);
    EXPECT_NEAR(rmse, std::sqrt(0.5), 1e-5);
    EXPECT_NEAR(lum, 1.0, 1e-5);
    EXPECT_THROW(ErrorLog(ref, 4, 4, 1.0, ""), InputError) << "a reference of another size is refused";
}

TEST(Tools, RenderLogsErrorAndReferenceEstimatesItsOwn) {
    std::string ref = mlt_test::tmp_path("tools_ref.exr"), csv = mlt_test::tmp_path("tools_log.csv");
    int rc = 0;
    std::string out = mlt_test::run_mlt("reference " + mlt_test::scene_path("cornell.gltf") +
                                  " --width 24 --height 24 --spp 64 --quiet -o " + ref, &rc);
    ASSERT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("estimated remaining relMSE"), std::string::npos) << out;
    out = mlt_test::run_mlt("render " + mlt_test::scene_path("cornell.gltf") + " --width 24 --height 24 --time 2 --quiet --reference " +
                      ref + " --log-every 0.25 --log " + csv + " -o " + mlt_test::tmp_path("tools_img.exr"),
                  &rc);
    ASSERT_EQ(rc, 0) << out;
    std::ifstream f(csv);
    std::string line;
    int rows = 0;
    double last_rel = 1e9;
    while (std::getline(f, line))
        if (rows++ > 0) last_rel = std::atof(line.substr(line.find(',', line.find(',') + 1) + 1).c_str());
    EXPECT_GE(rows, 4) << "header and several rows over 2 s at 0.25 s intervals";
    EXPECT_LT(last_rel, 0.05) << "a 2 s render of a 24x24 Cornell box is close to a 64 spp reference";
    out = mlt_test::run_mlt("compare " + mlt_test::tmp_path("tools_img.exr") + " " + ref, &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("relMSE"), std::string::npos) << out;
}

// The variance `mlt reference --parts N --variance` writes is the variance of
// its pixels: two references with other seeds differ by (A - B)^2 with
// expectation var_A + var_B. Over 48x48 pixels and variances from 8 parts the
// ratio of the sums is 1 within [0.7, 1.4]. (The Sobol' sampler leaves the
// variance in the few pixels on edges, where the pixel's integrand is not
// smooth; at 24x24 ten pixels held 78% of it and the ratio spread over
// 0.5-1.9 across seeds; at 48x48 four pairs gave 0.88-1.19.)
TEST(Tools, ReferenceVarianceMatchesTheSpreadOfIndependentReferences) {
    std::string a = mlt_test::tmp_path("var_a.exr"), b = mlt_test::tmp_path("var_b.exr");
    std::string va = mlt_test::tmp_path("var_a_var.exr"), vb = mlt_test::tmp_path("var_b_var.exr");
    int rc = 0;
    for (int k = 0; k < 2; ++k) {
        std::string out = mlt_test::run_mlt("reference " + mlt_test::scene_path("cornell.gltf") +
                                                " --width 48 --height 48 --spp 256 --parts 8 --quiet --seed " +
                                                std::to_string(5 + k) + " -o " + (k ? b : a) + " --variance " + (k ? vb : va),
                                            &rc);
        ASSERT_EQ(rc, 0) << out;
        EXPECT_NE(out.find("in 8 parts"), std::string::npos) << out;
    }
    int w = 0, h = 0;
    auto ia = read_image(a, &w, &h), ib = read_image(b, &w, &h), xa = read_image(va, &w, &h), xb = read_image(vb, &w, &h);
    double d2 = 0, v = 0;
    for (size_t i = 0; i < ia.size(); ++i) {
        ASSERT_GE(xa[i], 0.0f);
        d2 += (ia[i] - ib[i]) * (ia[i] - ib[i]);
        v += xa[i] + xb[i];
    }
    std::printf("mean (A - B)^2 / mean (var A + var B) = %.3f\n", d2 / v);
    EXPECT_GT(d2 / v, 0.7);
    EXPECT_LT(d2 / v, 1.4);
    // `compare A B --variance varB` takes B's share out of A's relMSE: what is
    // left estimates A's own, which A's variance gives too. The 6% of each
    // mean above doubles in the subtraction, and relMSE divides by the noisy
    // B^2 (pixels B overestimates weigh less): [0.5, 1.6].
    std::string out = mlt_test::run_mlt("compare " + a + " " + b + " --variance " + vb, &rc);
    ASSERT_EQ(rc, 0) << out;
    double left = 0, adds = 0;
    size_t at = out.find("relMSE less the reference's own noise");
    ASSERT_NE(at, std::string::npos) << out;
    ASSERT_EQ(std::sscanf(out.c_str() + at, "relMSE less the reference's own noise %lf (the reference adds %lf)", &left,
                          &adds), 2)
        << out;
    double own = reference_rel_mse(ia, xa);
    std::printf("compare: %.4g left after the reference's %.4g; A's own from its variance %.4g\n", left, adds, own);
    EXPECT_GT(left / own, 0.5);
    EXPECT_LT(left / own, 1.6);
    out = mlt_test::run_mlt("compare " + a + " " + b + " --variance " + mlt_test::scene_path("cornell.gltf"), &rc);
    EXPECT_EQ(WEXITSTATUS(rc), 1) << "a variance that is not an image: " << out;
}

// `compare --diff` on a known pair: a 4x2 reference of 1s and an image equal
// to it but in three pixels (10% high, 3x, NaN). Each pixel's colour is the
// ramp's at log10 of its relative error between the scale's ends (0.001, 1),
// errors at or above 1 the last colour, NaN magenta; a bar below. `--crop`
// measures one pixel: relMSE 0.1^2 / 1.01. An 8-bit sRGB PNG of 0.5 is decoded
// (read as linear it would be 188/255 = 0.737, relMSE 0.22 against 0.5).
TEST(Tools, CompareDiffCropAndSrgb) {
    mlt_test::ensure_tmp_dir();
    const std::string ref = mlt_test::unique_tmp(mlt_test::tmp_path("cmp_ref.exr"));
    const std::string img = mlt_test::unique_tmp(mlt_test::tmp_path("cmp_img.exr"));
    const std::string diff = mlt_test::unique_tmp(mlt_test::tmp_path("cmp_diff.png"));
    std::vector<float> r(4 * 2 * 3, 1.0f), x = r;
    for (int c = 0; c < 3; ++c) {
        x[3 * 1 + c] = 1.1f;
        x[3 * 2 + c] = 3.0f;
        x[3 * 5 + c] = NAN;
    }
    write_image(ref, 4, 2, r);
    write_image(img, 4, 2, x);
    int rc = 0;
    std::string out = mlt_test::run_mlt("compare " + img + " " + ref + " --diff " + diff, &rc);
    ASSERT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("1 pixels at or above 1, 1 not finite"), std::string::npos) << out;
    auto in = OIIO::ImageInput::open(diff);
    ASSERT_TRUE(in) << diff;
    const int w = in->spec().width, h = in->spec().height;
    ASSERT_EQ(w, 4);
    ASSERT_EQ(h, 2 + 1 + 6) << "the picture, a one-row gap, a 6-row bar";
    EXPECT_NE(in->spec().get_string_attribute("ImageDescription").find("log scale from 0.001"), std::string::npos);
    std::vector<unsigned char> px((size_t)w * h * 3);
    ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
    in->close();
    auto at = [&](int i) { return std::vector<int>{px[3 * i], px[3 * i + 1], px[3 * i + 2]}; };
    auto ramp = [](double t) {
        unsigned char c[3];
        error_ramp((float)t, c);
        return std::vector<int>{c[0], c[1], c[2]};
    };
    EXPECT_EQ(ramp(0), (std::vector<int>{68, 1, 84})) << "dark blue first";
    EXPECT_EQ(ramp(1), (std::vector<int>{253, 231, 37})) << "yellow last";
    EXPECT_EQ(at(0), ramp(0)) << "no error: the first colour";
    const double e1 = 0.1 / std::sqrt(1.01);
    EXPECT_EQ(at(1), ramp((std::log10(e1) + 3) / 3)) << "10% off";
    EXPECT_EQ(at(2), ramp(1)) << "an error of 2: the last colour";
    EXPECT_EQ(at(5), (std::vector<int>{255, 0, 255})) << "NaN";
    EXPECT_EQ(at(4 * 8), ramp(0)) << "the bar's last row starts at the low end";
    EXPECT_EQ(at(4 * 8 + 3), ramp(1)) << "and ends at the high end";
    EXPECT_EQ(at(4 * 3 + 3), (std::vector<int>{255, 255, 255})) << "a tick at 1, the bar's right end";

    out = mlt_test::run_mlt("compare " + img + " " + ref + " --crop 1,0,1,1", &rc);
    ASSERT_EQ(rc, 0) << out;
    double rel = -1;
    size_t p = out.find("relMSE ");
    ASSERT_NE(p, std::string::npos) << out;
    ASSERT_EQ(std::sscanf(out.c_str() + p, "relMSE %lf", &rel), 1) << out;
    EXPECT_NEAR(rel, 0.01 / 1.01, 1e-5) << out;
    for (const char* bad : {"--crop 3,0,2,1", "--crop 1,2,3", "--crop 0,0,0,1", "--diff-range 1,0.1", "--diff d.exr"}) {
        out = mlt_test::run_mlt("compare " + img + " " + ref + " " + bad, &rc);
        EXPECT_EQ(WEXITSTATUS(rc), 2) << bad << ": " << out;
        EXPECT_EQ(mlt_test::error_lines(out), 1) << bad << ": " << out;
    }

    const std::string png = mlt_test::unique_tmp(mlt_test::tmp_path("cmp_half.png"));
    const std::string half = mlt_test::unique_tmp(mlt_test::tmp_path("cmp_half.exr"));
    write_image(png, 4, 2, std::vector<float>(24, 0.5f));
    write_image(half, 4, 2, std::vector<float>(24, 0.5f));
    out = mlt_test::run_mlt("compare " + png + " " + half, &rc);
    ASSERT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("decoded from sRGB"), std::string::npos) << out;
    p = out.find("relMSE ");
    ASSERT_NE(p, std::string::npos) << out;
    ASSERT_EQ(std::sscanf(out.c_str() + p, "relMSE %lf", &rel), 1) << out;
    EXPECT_LT(rel, 1e-4) << "one 8-bit step near 0.5 is 0.4%: " << out;
    for (const auto& f : {ref, img, diff, png, half}) std::remove(f.c_str());
}

// The progress line: the share done, the seconds, the rate and the time left
// (seconds x (1 - f) / f), in minutes or hours when long; without a stop
// condition only the seconds and the rate; the reference-free relMSE estimate
// last, when there is one.
TEST(Progress, LineShowsRateAndEta) {
    EXPECT_EQ(progress_text(0.25, 10.0, 2.5e6, "samples"), " 25.0%  10.0 s  250k samples/s  ETA 30 s");
    EXPECT_EQ(progress_text(0.02, 60.0, 1.2e9, "mutations"), "  2.0%  60.0 s  20.0M mutations/s  ETA 49 min");
    EXPECT_EQ(progress_text(0.001, 60.0, 1e3, "samples"), "  0.1%  60.0 s  17 samples/s  ETA 16.6 h");
    EXPECT_EQ(progress_text(-1, 3.0, 3.69e6, "samples"), "3.0 s  1.23M samples/s");
    EXPECT_EQ(progress_text(0.0, 0.0, 0, "samples"), "  0.0%  0.0 s");
    EXPECT_EQ(progress_text(1.0, 5.0, 10, "samples"), "100.0%  5.0 s  2 samples/s");
    EXPECT_EQ(progress_text(0.5, 2.0, 2e6, "samples", 0.00123), " 50.0%  2.0 s  1.00M samples/s  ETA 2 s  est. relMSE 0.0012");
}

// The reference-free estimate on synthetic halves: 64x64 pixels of value
// 0.5, halves of n/2 samples each with Gaussian noise of per-sample standard
// deviation s, so the full mean's true relMSE is s^2 / n / (0.25 + 0.01). The
// estimate of 12288 pixel channels is within 5% of it (its own spread is
// sqrt(2 / 12288) = 1.3%). A firefly (one sample of 400 in one half of one
// pixel) adds its own squared error (200/n)^2 / 0.26 to that pixel: the
// estimate sees it within 10% (with the pixel's own value as the reference's
// stand-in it saw 1/1500 of it); and with one half empty there is none.
TEST(ErrorEstimate, HalvesGiveTheFullMeansRelMse) {
    const int w = 64, h = 64;
    const double n = 64, s = 0.3, r = 0.5;
    std::mt19937 rng(7);
    std::normal_distribution<double> g(0.0, s / std::sqrt(n / 2));
    std::vector<float> full(3 * w * h), half(3 * w * h);
    for (size_t i = 0; i < full.size(); ++i) {
        const double a = r + g(rng), b = r + g(rng);
        half[i] = (float)a;
        full[i] = (float)((a + b) / 2);
    }
    const double truth = s * s / n / (r * r + 0.01);
    const double e = half_image_rel_mse(full, n, half, n / 2, w, h);
    std::printf("estimate %.5g, true %.5g (ratio %.3f)\n", e, truth, e / truth);
    EXPECT_NEAR(e / truth, 1.0, 0.05);
    const size_t p = 3 * (20 * w + 30) + 1;
    const double spike = 400.0 / (n / 2);  // one sample of 400 in a half of n / 2
    half[p] += (float)spike;
    full[p] += (float)(spike / 2);
    const double with = half_image_rel_mse(full, n, half, n / 2, w, h);
    const double firefly = (spike / 2) * (spike / 2) / (r * r + 0.01) / full.size();
    std::printf("firefly: estimate rose by %.5g, its own relMSE share %.5g\n", with - e, firefly);
    EXPECT_NEAR((with - e) / firefly, 1.0, 0.1);
    EXPECT_LT(half_image_rel_mse(full, n, half, n, w, h), 0) << "the other half is empty";
}

// --target-error on every integrator: the render stops once the estimate
// reaches the target, and the true relMSE against the committed 48x48
// reference (pt, 32768 spp, depth 8; its own noise is ~1e-5 here) is at most
// 1.5x the target (the bound) and above a third of it (the estimate
// is taken every tenth of the time so far, so a render stops within ~10% of
// where it reached the target, and the estimate read 0.76-1.24x the truth over
// the integrators and scenes measured: docs/usage.md). The chains' target is
// looser (0.008) so that each stops within a few seconds. mmlt --hybrid,
// whose parts run one after the other, refuses it.
TEST(ErrorEstimate, TargetErrorStopsNearTheTarget) {
    auto ls = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 48, 48);
    int w = 0, h = 0;
    auto ref = read_image(std::string(MLT_SOURCE_DIR) + "/tests/data/ref_cornell_48.exr", &w, &h);
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
        const std::string name = integ;
        const double target = name == "pt" || name == "bdpt" ? 0.001 : 0.008;
        RenderSettings st;
        st.integrator = integ;
        st.max_depth = 8;
        st.target_error = target;
        st.time_limit = 60;  // a guard: it stops in a few seconds
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        const double truth = mlt_test::rel_mse(img, ref);
        std::printf("%s: stopped after %.2f s, %llu samples; estimate %.4g, true relMSE %.4g (target %g)\n", integ,
                    rs.seconds, rs.samples, rs.est_rel_mse, truth, target);
        EXPECT_NE(rs.extra_text.find("stopped at --target-error"), std::string::npos) << integ << ": " << rs.extra_text;
        EXPECT_GE(rs.est_rel_mse, 0) << integ;
        EXPECT_LE(rs.est_rel_mse, target * 1.05) << integ << ": the last estimate, taken after the stop";
        EXPECT_LT(truth, 1.5 * target) << integ;
        EXPECT_GT(truth, target / 3) << integ;
    }
    // Without --time or --spp the target alone stops a chain integrator (the chains' default budget of
    // 16 path evaluations per pixel applies only when no stop is given).
    int rc = 0;
    std::string out = mlt_test::run_mlt("render " + mlt_test::scene_path("cornell.gltf") +
                                            " --integrator erpt --width 32 --height 32 --max-depth 8 --target-error 0.01 -o " +
                                            mlt_test::tmp_path("target_erpt.exr"),
                                        &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("stopped at --target-error"), std::string::npos) << out;
    out = mlt_test::run_mlt("render " + mlt_test::scene_path("cornell.gltf") +
                                            " --integrator mmlt --hybrid 0.5 --target-error 0.01 --quiet -o " +
                                            mlt_test::tmp_path("target_hybrid.exr"),
                                        &rc);
    EXPECT_EQ(WEXITSTATUS(rc), 2) << out;
    EXPECT_NE(out.find("--target-error"), std::string::npos) << out;
}

// --integrator auto: the candidates follow the scene (mmlt --hybrid only with
// delta scattering); each pilot is listed with its estimate, and the winner
// is the one with the smallest estimated relMSE x seconds; the image it
// renders is the scene's (mean luminance within 3% of the committed 48x48
// reference at depth 8: the pilots' and winner's noise at this size is below
// 1%). Refusals: without --time, with --spp or --target-error.
TEST(Auto, PilotsRankByEstimatedCostAndTheWinnerRenders) {
    auto cornell = mlt_test::load(mlt_test::scene_path("cornell.gltf"), 48, 48);
    auto caustic = mlt_test::load(mlt_test::scene_path("caustic.gltf"), 48, 48);
    EXPECT_FALSE(scene_has_delta(cornell.scene));
    EXPECT_TRUE(scene_has_delta(caustic.scene));
    std::vector<AutoCandidate> a = auto_candidates(cornell.scene, 30), b = auto_candidates(caustic.scene, 30);
    ASSERT_EQ(a.size(), 4u);
    ASSERT_EQ(b.size(), 5u);
    EXPECT_EQ(b.back().integrator, "mmlt");
    EXPECT_EQ(b.back().hybrid, 0.5);
    double pilots = 0;
    for (const auto& c : a) pilots += c.pilot_seconds;
    EXPECT_LT(pilots, 0.2 * 30) << "the pilots take a fifth of a 30 s render at most";

    RenderSettings st;
    st.integrator = "auto";
    st.max_depth = 8;
    st.time_limit = 8;
    RenderStats rs;
    auto img = mlt_test::render_image(cornell, st, &rs);
    std::printf("%s\n%s\n", rs.extra_text.substr(0, rs.extra_text.find('\n')).c_str(), rs.extra_json.c_str());
    const std::string& j = rs.extra_json;
    std::regex pilot("\\{\"integrator\": \"([a-z .0-9-]+)\", \"seconds\": [0-9.e+-]+, \"estimated_rel_mse\": [0-9.e+-]+, "
                     "\"cost\": ([0-9.e+-]+)\\}");
    std::string best;
    double best_cost = INFINITY;
    int n = 0;
    for (auto it = std::sregex_iterator(j.begin(), j.end(), pilot); it != std::sregex_iterator(); ++it, ++n) {
        const double cost = std::stod((*it)[2]);
        if (cost >= 0 && cost < best_cost) {
            best_cost = cost;
            best = (*it)[1];
        }
    }
    EXPECT_EQ(n, 4) << j;
    ASSERT_FALSE(best.empty()) << "no pilot gave an estimate: " << j;
    EXPECT_NE(j.find("\"chosen\": \"" + best + "\""), std::string::npos) << j;
    EXPECT_EQ(rs.integrator, best);
    int w = 0, h = 0;
    auto ref = read_image(std::string(MLT_SOURCE_DIR) + "/tests/data/ref_cornell_48.exr", &w, &h);
    EXPECT_NEAR(mlt_test::mean_luminance(img) / mlt_test::mean_luminance(ref), 1.0, 0.03);

    const std::string scene = mlt_test::scene_path("cornell.gltf") + " --integrator auto --quiet -o " + mlt_test::tmp_path("auto.exr");
    for (const char* extra : {"", " --time 5 --spp 4", " --time 5 --target-error 0.01"}) {
        int rc = 0;
        std::string out = mlt_test::run_mlt("render " + scene + extra, &rc);
        EXPECT_EQ(WEXITSTATUS(rc), 2) << extra << ": " << out;
        EXPECT_EQ(mlt_test::error_lines(out), 1) << out;
    }
}

// bdpt makes references too (independent samples); a chain integrator does not.
TEST(Tools, ReferenceTakesPtOrBdpt) {
    int rc = 0;
    std::string out = mlt_test::run_mlt("reference " + mlt_test::scene_path("cornell.gltf") +
                                            " --integrator bdpt --width 16 --height 16 --spp 16 --parts 2 --quiet -o " +
                                            mlt_test::tmp_path("ref_bdpt.exr"),
                                        &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("in 2 parts"), std::string::npos) << out;
    out = mlt_test::run_mlt("reference " + mlt_test::scene_path("cornell.gltf") +
                                " --integrator pssmlt --width 16 --height 16 --spp 16 --quiet -o " +
                                mlt_test::tmp_path("ref_pssmlt.exr"),
                            &rc);
    EXPECT_EQ(WEXITSTATUS(rc), 1) << out;
    EXPECT_NE(out.find("expected pt or bdpt"), std::string::npos) << out;
}

TEST(Tools, BenchReportsEveryFigure) {
    int rc = 0;
    std::string json = mlt_test::tmp_path("bench.json");
    std::string out = mlt_test::run_mlt("bench " + mlt_test::scene_path("cornell.gltf") +
                                  " --device 0 --seconds 0.05 --width 16 --height 16 --json " + json, &rc);
    ASSERT_EQ(rc, 0) << out;
    for (const char* what : {"primary (coherent)", "random (incoherent)", "shadow (any hit)", "path samples/s",
                             "mutations/s", "program pt.cl: cold", "mlt --manifold all"})
        EXPECT_NE(out.find(what), std::string::npos) << what << "\n" << out;
    std::ifstream f(json);
    std::stringstream ss;
    ss << f.rdbuf();
    for (const char* key : {"\"embree_1\"", "\"embree_1M\"", "\"ours\"", "\"stage_ms\"", "\"bytes_per_chain\"",
                            "\"pt_generic_samples_per_s\"", "\"mlt_manifold\"", "\"walks_per_s\""})
        EXPECT_NE(ss.str().find(key), std::string::npos) << key;
}

}  // namespace
