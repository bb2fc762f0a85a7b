// The shared BSDF header in double precision: every `float` of this
// translation unit is a double, in a namespace of its own. Only this file may
// include the shared headers this way.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "bsdf_double.h"

#define float double
#define mlt_cl mlt_cl_f64
#include "shared/bsdf.h"
#undef mlt_cl
#undef float

namespace bsdf_f64 {

double eval_pdf(const Params& q, const double wo[3], const double wi[3], double f[3]) {
    using namespace mlt_cl_f64;
    BsdfParams p;
    p.base = make_float3(q.base[0], q.base[1], q.base[2]);
    p.spec_color = make_float3(q.spec_color[0], q.spec_color[1], q.spec_color[2]);
    p.metallic = q.metallic;
    p.alpha = q.alpha;
    p.specular = q.specular;
    p.ior = q.ior;
    p.transmission = q.transmission;
    p.thin = q.thin;
    p.delta = q.delta;
    float3 o = make_float3(wo[0], wo[1], wo[2]), i = make_float3(wi[0], wi[1], wi[2]);
    float3 r = bsdf_eval(&p, o, i);
    f[0] = r.x;
    f[1] = r.y;
    f[2] = r.z;
    return bsdf_pdf(&p, o, i);
}

}  // namespace bsdf_f64
