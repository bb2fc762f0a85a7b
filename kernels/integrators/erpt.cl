/* erpt.cl: energy redistribution path tracing in path space (lens.h).
 * erpt_seed: one pt sample per pixel; deposits the paths no perturbation can
 *   move, keeps one movable path (seeds[pixel]) and its energy (energy[pixel]).
 *   reads: scene; writes: film, seeds, energy, ray_count.
 * erpt_chains: chain id starts at seeds[starts[id]] and makes `steps` lens
 *   perturbations (caustic perturbations for E D S+ L paths), depositing ed / steps of energy after each (expected
 *   values: the proposal with weight a, the current path with 1 - a).
 *   reads: scene, seeds, starts; writes: film, ray_count, stats (accepted,
 *   proposed, chains that could not evaluate their seed, summed per-chain
 *   mean jump in pixels x 1024 of the accepted moves, longest run of
 *   rejections; then accepted, proposed and jump of caustic perturbations;
 *   from LENS_STATS, per lens size: proposed, accepted, sum of a jump^2; from
 *   ANGLE_STATS the same for the caustic angle's sizes). The perturbations'
 *   sizes are drawn per step from lens_cdf and angle_cdf (lens.h). */
#include "lens.h"

__kernel void erpt_seed(SCENE_PARAMS, __global float* film, __global PathState* seeds, __global float* energy,
                        __global uint* ray_count, uint seed, uint sample) {
    int pix = get_global_id(0);
    Scene s = make_scene(SCENE_ARGS);
    int w = info->camera.width, h = info->camera.height;
    if (pix >= w * h) return;
    Sampler smp = sampler_pt(seed, 0x65727074u, (uint)pix, sample);
    float fx = (float)(pix % w) + sampler_get(&smp, 0), fy = (float)(pix / w) + sampler_get(&smp, 1);
    PathState x;
    float e = 0.0f;
    uint rays = 0;
    float3 c = lens_seed(&s, &smp, fx, fy, &x, &e, &rays);
    if (bd_nonzero(c)) film_splat(film, info, fx, fy, c);
    energy[pix] = e;
    if (e > 0.0f) seeds[pix] = x;
    atomic_add(ray_count, rays);
}

__kernel void erpt_chains(SCENE_PARAMS, __global float* film, const __global PathState* seeds,
                          const __global uint* starts, __global uint* ray_count, __global uint* stats, uint count,
                          uint steps, float ed, uint seed, uint gen, float4 lens_cdf, float4 angle_cdf,
                          float jump_cap) {
    uint id = get_global_id(0);
    if (id >= count) return;
    Scene s = make_scene(SCENE_ARGS);
    PathState x = seeds[starts[id]];
    uint rays = 0;
    int caustic = ps_kind(&x) == PS_CAUSTIC;
    float ux, uy;
    float3 fx = ps_eval_self(&s, &x, &ux, &uy, &rays);
    float3 w = x.anchor.wo.xyz;  /* caustic: the direction leaving the light */
    float Fx = luminance(fx);
    float dep = ed / (float)steps;
    if (!(Fx > 0.0f) || !isfinite(Fx)) {
        /* The seed's path does not evaluate as its structure says (a
         * shading-normal case pt let through): its energy stays where it is. */
        float3 c = x.f.xyz;
        float lc = luminance(c);
        if (lc > 0.0f && isfinite(lc)) film_splat(film, info, x.u.x, x.u.y, c * (ed / lc));
        atomic_add(ray_count, rays);
        atomic_inc(stats + 2);
        return;
    }
    uint acc = 0, run = 0, longest = 0;
    float jump = 0.0f;
    uint lprop[LENS_SIZES] = {0, 0, 0}, lacc[LENS_SIZES] = {0, 0, 0};
    float ljump2[LENS_SIZES] = {0.0f, 0.0f, 0.0f};
    for (uint l = 0; l < steps; ++l) {
        Rand4 r = rng4(seed, gen, id, l, 0u, 0x6c656e73u);
        float vx, vy;
        float3 fy, w2 = w;
        int size = lens_pick(caustic ? angle_cdf : lens_cdf, uint_to_unit(r.w));
        if (caustic) {
            w2 = caustic_dir(w, caustic_t2_size(size), uint_to_unit(r.x), uint_to_unit(r.y));
            fy = caustic_eval(&s, &x, w2, &vx, &vy, &rays);
        } else {
            float2 off = lens_offset(LENS_R1, lens_r2_of(&s, size), uint_to_unit(r.x), uint_to_unit(r.y));
            vx = ux + off.x;
            vy = uy + off.y;
            fy = lens_eval(&s, &x, vx, vy, &rays) * x.suffix.xyz;
        }
        float Fy = luminance(fy);
        if (!(Fy > 0.0f) || !isfinite(Fy)) { Fy = 0.0f; fy = (float3)(0.0f); }
        float a = fmin(1.0f, Fy / Fx);
        if (a > 0.0f) film_splat(film, info, vx, vy, fy * (dep * a / Fy));
        if (a < 1.0f) film_splat(film, info, ux, uy, fx * (dep * (1.0f - a) / Fx));
        ++lprop[size];
        lens_credit(ljump2, size, a, length((float2)(vx - ux, vy - uy)), jump_cap);
        if (uint_to_unit(r.z) < a) {
            ++lacc[size];
            jump += length((float2)(vx - ux, vy - uy));
            ux = vx; uy = vy; fx = fy; Fx = Fy; w = w2;
            ++acc;
            run = 0;
        } else {
            longest = max(longest, ++run);
        }
    }
    /* stats: [0, 1, 3] lens accepted, proposed, jump; [5, 6, 7] the same for caustic perturbations */
    int k = caustic ? 5 : 0;
    atomic_add(ray_count, rays);
    atomic_add(stats + k, acc);
    atomic_add(stats + k + 1, steps);
    atomic_add(stats + (caustic ? 7 : 3), (uint)(jump * 1024.0f / (float)max(1u, steps)));
    atomic_max(stats + 4, longest);
    /* a chain makes one kind of perturbation: its counters go to the lens or the angle sizes */
    int base = caustic ? ANGLE_STATS : LENS_STATS;
    for (int k = 0; k < LENS_SIZES; ++k) {
        atomic_add(stats + base + 3 * k, lprop[k]);
        atomic_add(stats + base + 3 * k + 1, lacc[k]);
        atomic_add(stats + base + 3 * k + 2, (uint)(ljump2[k] * 64.0f / (float)steps));
    }
}
