/* bsdf_params.h: the BSDF parameters the test kernels take as 16 floats
 * (tests/bsdf_params.h packs them on the host). */
#ifndef MLT_TESTS_BSDF_PARAMS_H
#define MLT_TESTS_BSDF_PARAMS_H
#include "shared/bsdf.h"

static inline BsdfParams bsdf_params_unpack(const __global float* prm) {
    BsdfParams p;
    p.base = (float3)(prm[0], prm[1], prm[2]);
    p.spec_color = (float3)(prm[3], prm[4], prm[5]);
    p.metallic = prm[6]; p.alpha = prm[7]; p.specular = prm[8]; p.ior = prm[9];
    p.transmission = prm[10]; p.thin = (int)prm[11]; p.delta = (int)prm[12];
    return p;
}
#endif
