// bdpt.cpp: bidirectional path tracing with independent samples
// (kernels/integrators/bdpt.cl): per sample one light subpath, kept on the
// device for the camera subpath to connect to, and one camera subpath through
// the pixel. The film takes the camera estimates and the light-tracing
// splats, both normalised by samples per pixel (bdpt.h explains the 1/N_L).
#include <algorithm>

#include "gpu_scene.h"
#include "render.h"

namespace mlt {

// Work items per launch: their light vertices (max_depth x sizeof(LightVertex)
// each) within 1/8 of the device's memory and its largest allocation, at
// most 2^16 and at least one work-group's worth.
size_t bdpt_batch(const DeviceInfo& d, int max_depth, size_t npix) {
    size_t per = (size_t)std::max(1, max_depth) * sizeof(LightVertex);
    size_t mem = std::min<size_t>(d.global_mem / 8, d.max_alloc > 0 ? d.max_alloc : d.global_mem);
    size_t n = std::clamp<size_t>(mem / per, 256, 65536);
    return std::min(n, npix);
}

RenderStats render_bdpt(RenderContext& ctx, Film& film) {
    SampleIntegrator bd;
    bd.name = "bdpt";
    bd.program = "integrators/bdpt.cl";
    if (ctx.settings.path_class) bd.defines = " -DPATH_CLASS=" + std::to_string(ctx.settings.path_class);
    else if (ctx.settings.mnee_for("bdpt") && !mnee_blocked_by_alpha(ctx.scene, ctx.settings.mnee == 1))
        bd.defines = " -DBD_MNEE";
    // Rays per sample grow with the connections (about the product of the
    // subpath lengths): flush often enough that the 32-bit counter cannot wrap.
    bd.max_pending = 16;
    const int depth = ctx.settings.max_depth;
    const unsigned seed = ctx.settings.seed;
    const int mode = sampler_mode(ctx.settings.sampler);
    const size_t npix = (size_t)ctx.scene.camera.width * ctx.scene.camera.height;
    bd.make = [=](Device& dev, const GpuScene& gs, Program& prog, Buffer& film_buf, Buffer& rays) {
        cl_kernel k = prog.kernel("bdpt");
        size_t batch = bdpt_batch(dev.info(), depth, npix);
        auto lverts = std::make_shared<Buffer>(
            dev.alloc(batch * std::max(1, depth) * sizeof(LightVertex), nullptr, "BDPT light vertices"));
        SamplePass p;
        p.scratch_bytes = lverts->bytes();
        p.run = [&dev, &gs, &film_buf, &rays, k, batch, lverts, seed, mode, npix](unsigned first, unsigned n, unsigned stream) {
            for (size_t off = 0; off < npix; off += batch) {
                size_t count = std::min(batch, npix - off);
                cl_uint i = gs.bind(k, 0);
                set_arg(k, i++, film_buf);
                set_arg(k, i++, *lverts);
                set_arg(k, i++, rays);
                set_arg(k, i++, (cl_uint)seed);
                set_arg(k, i++, (cl_int)mode);
                set_arg(k, i++, (cl_uint)stream);
                set_arg(k, i++, (cl_uint)off);
                set_arg(k, i++, (cl_uint)count);
                set_arg(k, i++, (cl_uint)first);
                set_arg(k, i++, (cl_uint)n);
                dev.run(k, count);
            }
        };
        return p;
    };
    return render_samples(ctx, film, bd);
}

}  // namespace mlt
