// bsdf_double.h: the shared BSDF (kernels/shared/bsdf.h) compiled once more
// with every float as double (bsdf_double.cpp), as the reference for the
// float-versus-double test. Plain arrays at the boundary so the two
// instantiations never meet.
#pragma once

namespace bsdf_f64 {

struct Params {
    double base[3], spec_color[3];
    double metallic, alpha, specular, ior, transmission;
    int thin, delta;
};
// f(wo, wi) (non-delta part) into f[3]; returns the pdf of sampling wi.
double eval_pdf(const Params& p, const double wo[3], const double wi[3], double f[3]);

}  // namespace bsdf_f64
