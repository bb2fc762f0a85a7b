// bsdf_params.h: BsdfParams as the 16 floats the test kernels read
// (kernels/tests/bsdf_params.h unpacks them on the device).
#pragma once
#include "shared/bsdf.h"

inline void pack_bsdf_params(const mlt::BsdfParams& p, float prm[16]) {
    const float v[16] = {p.base.x, p.base.y, p.base.z, p.spec_color.x, p.spec_color.y, p.spec_color.z, p.metallic, p.alpha,
                         p.specular, p.ior, p.transmission, (float)p.thin, (float)p.delta, 0, 0, 0};
    for (int i = 0; i < 16; ++i) prm[i] = v[i];
}
