// Estimator properties on analytic scenes (closed furnaces, whose answer is
// known exactly and independent of our path tracer): chains keep converging
// (no plateau), PMC cut mid-generation stays unbiased, the Gaussian filter's
// border pixels equal its interior ones.
#include <cstdio>
#include <cstdlib>

#include "common.h"

using namespace mlt;

namespace {

double json_number(const std::string& json, const std::string& key) {
    auto pos = json.find("\"" + key + "\": ");
    return pos == std::string::npos ? NAN : std::atof(json.c_str() + pos + key.size() + 4);
}

// relMSE of a furnace image against its analytic value.
double furnace_relmse(const std::vector<float>& img, double value) {
    return mlt_test::rel_mse(img, std::vector<float>(img.size(), (float)value));
}

// A correct chain's error falls as 1/M: four times the mutations give a
// quarter of the relMSE. A plateau (chains that replay each other's numbers,
// as the shared 32-bit cycle did: relMSE x mutations grew 1.8x over 100 s)
// gives a ratio near 1. Tolerance: the relMSE of a 24x24 grey image is a mean
// of 576 pixel errors, so each figure carries ~6-10% relative noise (chain
// correlation between pixels included); 0.35 is 0.25 plus more than four of
// those on the ratio.
TEST(Estimators, PssmltHasNoPlateau) {
    std::string path = mlt_test::furnace_scene(0.5, 1.0);
    auto ls = mlt_test::load(path, 24, 24);
    RenderSettings st;
    st.integrator = "pssmlt";
    st.max_depth = 64;
    st.chains = 64;
    double e[2];
    int spp[2] = {256, 1024};
    for (int k = 0; k < 2; ++k) {
        st.spp = spp[k];
        double sum = 0;
        const int seeds = 3;  // the mean over seeds steadies the ratio
        for (int s = 0; s < seeds; ++s) {
            st.seed = 11 + s;
            sum += furnace_relmse(mlt_test::render_image(ls, st), 2.0);
        }
        e[k] = sum / seeds;
    }
    std::printf("pssmlt furnace relMSE: %g at T, %g at 4T, ratio %.3f (ideal 0.25)\n", e[0], e[1], e[1] / e[0]);
    EXPECT_LT(e[1], 0.35 * e[0]);
}

// PMC stopped after a fixed number of steps (the sample budget, no timing):
// the steps that ran are an unbiased fraction of their generation (the chain
// list is shuffled and every step's expected deposit is the same), so the
// image still has the furnace value, both when the first generation is cut
// and when a later one is.
TEST(Estimators, PmcCutMidGenerationKeepsTheFurnaceValue) {
    std::string path = mlt_test::furnace_scene(0.5, 1.0);
    auto ls = mlt_test::load(path, 24, 24);
    RenderSettings st;
    st.integrator = "pmc";
    st.max_depth = 64;
    st.chains = 64;
    st.seeds_per_chain = 8;
    st.chain_length = 32;
    // 24x24, 64 chains: 576 seeds and 128 chains x 32 mutations per
    // generation, 4672 evaluations: spp 3 (1728) stops in the first
    // generation, spp 12 (6912) in the second.
    for (int spp : {3, 12}) {
        st.spp = spp;
        RenderStats rs;
        auto img = mlt_test::render_image(ls, st, &rs);
        double gens = json_number(rs.extra_json, "generations");
        double mean = mlt_test::mean_luminance(img);
        std::printf("pmc cut at spp %d: %.3f generations, furnace mean %.4f (answer 2)\n", spp, gens, mean);
        ASSERT_TRUE(mlt_test::all_finite(img));
        EXPECT_GT(gens, 0.0);
        EXPECT_GT(gens - std::floor(gens), 0.01) << "the budget ends inside a generation";
        // Seed energy noise (chains started) plus the chains' own spread, from the image.
        double var = 0;
        for (float v : img) var += (v - mean) * (v - mean);
        double se = std::sqrt(var / (img.size() - 1) / (img.size() / 3.0));
        EXPECT_NEAR(mean, 2.0, 5 * se + mlt_test::pmc_mean_tolerance(rs, 2.0));
    }
}

// A wide filter near the border: part of it lies outside the image, where no
// samples are drawn. Before Film::image normalised by the part inside, border
// pixels came out 1.75% dark and corners 3.5%. An emitting furnace of albedo
// 0 has radiance exactly 1 on every path, so the only noise is that of the
// filter weights themselves: the mean of the border pixels (and for the path
// tracer, of the corners) must equal that of the interior within 5 standard
// errors of both, from the image's own pixel spread (PT at 4096 spp: about
// 0.03% on the border mean, well under the 1.75% the bug gave).
TEST(Estimators, GaussianFilterBorderEqualsInterior) {
    std::string path = mlt_test::furnace_scene(0.0, 1.0);
    auto ls = mlt_test::load(path, 24, 24);
    RenderSettings st;
    st.filter = "gaussian";
    st.max_depth = 4;
    for (const char* integ : {"pt", "bdpt", "pssmlt", "mmlt", "pmc", "erpt", "mlt"}) {
        st.integrator = integ;
        st.spp = std::string(integ) == "pt" ? 4096 : 1024;
        auto img = mlt_test::render_image(ls, st);
        // Mean and its squared standard error of the pixels where pick(x, y).
        auto stats = [&](auto pick, double* se2) {
            double s1 = 0, s2 = 0;
            int n = 0;
            for (int y = 0; y < 24; ++y)
                for (int x = 0; x < 24; ++x)
                    if (pick(x, y)) {
                        double v = img[3 * (y * 24 + x) + 1];
                        s1 += v; s2 += v * v; ++n;
                    }
            double m = s1 / n;
            *se2 = std::max(0.0, s2 / n - m * m) / n;
            return m;
        };
        auto edge = [](int x, int y) { return x == 0 || y == 0 || x == 23 || y == 23; };
        double seb, sei, sec;
        double mb = stats(edge, &seb), mi = stats([&](int x, int y) { return !edge(x, y); }, &sei);
        double mc = stats([](int x, int y) { return (x == 0 || x == 23) && (y == 0 || y == 23); }, &sec);
        std::printf("%s gaussian filter: border mean %.5f, corners %.5f, interior %.5f (se %.5f, %.5f, %.5f)\n", integ, mb,
                    mc, mi, std::sqrt(seb), std::sqrt(sec), std::sqrt(sei));
        EXPECT_NEAR(mb, mi, 5 * std::sqrt(seb + sei) + 1e-6) << integ;
        if (std::string(integ) == "pt") EXPECT_NEAR(mc, mi, 5 * std::sqrt(sec + sei) + 1e-6);
    }
}

}  // namespace
