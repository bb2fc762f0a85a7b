/* sampler_test.cl: the pixel sampler's numbers (sampler.h sampler_pixel),
 * for tests/sampler_test.cpp. Work item i = sample i of pixel `pixel`
 * (or, with per_pixel = 0, sample `pixel` of pixel i); writes dims numbers
 * per item: out[i * dims + d] = dimension d. */
#include "integrators/sampler.h"

__kernel void sampler_numbers(__global float* out, uint seed, uint pixel, int per_pixel, int dims, int mode, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    Sampler s = per_pixel ? sampler_pixel(seed, 0u, pixel, (uint)i, mode) : sampler_pixel(seed, 0u, (uint)i, pixel, mode);
    for (int d = 0; d < dims; ++d) out[(size_t)i * dims + d] = sampler_get(&s, d);
}
