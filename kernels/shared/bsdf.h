/* bsdf.h: the glTF 2.0 metallic-roughness BSDF (glTF spec Appendix B) with
 * KHR_materials_specular, _transmission, _ior and _volume, in a local frame
 * whose +z is the shading normal. Shared by host tests and kernels.
 *
 *   f = (1-m) * [ (1 - s*max(Fd)) * ((1-t) * diffuse + t * base * btdf) + s*Fd * brdf ]
 *       + m * Fc * brdf
 * with Fd the Schlick dielectric Fresnel (f0 from ior and the specular colour),
 * Fc the Schlick conductor Fresnel (f0 = base colour), brdf/btdf GGX with
 * height-correlated Smith masking (Heitz 2014) sampled by visible normals
 * (Heitz 2018). Solid transmission refracts (Walter et al. 2007, eq. 21 with
 * the radiance scale 1/eta^2); thin-walled transmission mirrors the reflected
 * lobe through the surface. Roughness below MLT_DELTA_ROUGHNESS turns the
 * brdf/btdf into exact delta lobes.
 *
 * Convention: wo points away from the surface toward the previous vertex; for
 * solid transmission wo.z < 0 means wo is inside the object. */
#ifndef MLT_BSDF_H
#define MLT_BSDF_H
#include "compat.h"
#include "sampling.h"
MLT_BEGIN

#define MLT_DELTA_ROUGHNESS 0.01f   /* alpha = roughness^2 < 1e-4 */
#define MLT_MIN_ALPHA 1e-4f

typedef struct {
    float3 base;
    float3 spec_color;
    float metallic;
    float alpha;          /* GGX alpha = roughness^2 */
    float specular;       /* KHR_materials_specular factor */
    float ior;
    float transmission;
    int thin;             /* thin-walled transmission */
    int delta;            /* smooth: exact delta reflection/transmission */
} BsdfParams;

typedef struct {
    float3 wi;            /* sampled direction, local frame */
    float3 weight;        /* f * |cos| / pdf, or the delta lobe's throughput */
    float pdf;            /* solid-angle pdf, or the lobe probability for a delta */
    float pdf_rev;        /* bsdf_sample_bidir: the pdf of sampling wo from wi (non-delta) */
    float eta2;           /* solid refraction: eta^2 (eta = n far side / n wo side), the radiance
                           * scale weight divides by; 1 otherwise. Russian roulette multiplies it
                           * back (pbrt-v3's etaScale) so a path in glass is not cut for the units. */
    int is_delta;
    int valid;
} BsdfSample;

MLT_FN float3 schlick3(float3 f0, float c) {
    float k = 1.0f - clamp(c, 0.0f, 1.0f);
    float k5 = (k * k) * (k * k) * k;
    return f0 + (make_float3(1.0f, 1.0f, 1.0f) - f0) * k5;
}

MLT_FN float3 dielectric_f0(const BsdfParams* p) {
    float r = (p->ior - 1.0f) / (p->ior + 1.0f);
    return fmin(p->spec_color * (r * r), make_float3(1.0f, 1.0f, 1.0f));
}

/* Dielectric Schlick Fresnel for cosine c on the wo side, relative eta =
 * n(other side) / n(wo side); uses the cosine in the rarer medium and returns
 * 1 under total internal reflection. */
MLT_FN float3 fresnel_dielectric(const BsdfParams* p, float c, float eta) {
    if (eta < 1.0f) {
        float sin2t = (1.0f - c * c) / (eta * eta);
        if (sin2t >= 1.0f) return make_float3(1.0f, 1.0f, 1.0f);
        c = sqrt(1.0f - sin2t);
    }
    return schlick3(dielectric_f0(p), c);
}

/* GGX distribution and Smith Lambda (isotropic). Written with sin^2 = x^2 + y^2
 * rather than 1 - cos^2: at alpha = 1e-4 the latter cancels to rounding noise
 * near the normal (and divided by zero), the former stays exact. */
MLT_FN float ggx_d(float3 h, float a) {
    float a2 = a * a;
    float d = h.x * h.x + h.y * h.y + h.z * h.z * a2;  /* = cos^2 (a^2 - 1) + 1 for unit h */
    return a2 / (MLT_PI * d * d);
}
MLT_FN float ggx_lambda(float3 w, float a) {
    float c2 = w.z * w.z;
    if (c2 <= 0.0f) return 0.0f;
    float t2 = (w.x * w.x + w.y * w.y) / c2;
    return 0.5f * (-1.0f + sqrt(1.0f + a * a * t2));
}
MLT_FN float ggx_g1(float3 w, float a) { return 1.0f / (1.0f + ggx_lambda(w, a)); }
MLT_FN float ggx_g2(float3 wo, float3 wi, float a) {
    return 1.0f / (1.0f + ggx_lambda(wo, a) + ggx_lambda(wi, a));
}

/* Visible-normal sampling for wo.z > 0 (Heitz 2018, JCGT 7(4)). */
MLT_FN float3 ggx_sample_vndf(float3 wo, float a, float u1, float u2) {
    float3 vh = normalize(make_float3(a * wo.x, a * wo.y, wo.z));
    float l2 = vh.x * vh.x + vh.y * vh.y;
    float3 t1 = l2 > 0.0f ? make_float3(-vh.y, vh.x, 0.0f) * rsqrt(l2) : make_float3(1.0f, 0.0f, 0.0f);
    float3 t2 = cross(vh, t1);
    float r = sqrt(u1);
    float phi = 2.0f * MLT_PI * u2;
    float cp, sp = mlt_sincos(phi, &cp);
    float p1 = r * cp;
    float p2 = r * sp;
    float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * safe_sqrt(1.0f - p1 * p1) + s * p2;
    float3 nh = t1 * p1 + t2 * p2 + vh * safe_sqrt(1.0f - p1 * p1 - p2 * p2);
    return normalize(make_float3(a * nh.x, a * nh.y, fmax(1e-7f, nh.z)));
}
/* pdf of h under VNDF sampling, times the Jacobian's common part: D_wo(h). */
MLT_FN float ggx_pdf_visible(float3 wo, float3 h, float a) {
    float oh = dot(wo, h);
    if (oh <= 0.0f || wo.z <= 0.0f) return 0.0f;
    return ggx_g1(wo, a) * oh * ggx_d(h, a) / wo.z;
}

MLT_FN float3 reflect_local(float3 wo, float3 h) { return h * (2.0f * dot(wo, h)) - wo; }

/* Refraction of wo about h with eta = n_t / n_i; returns 0 on total internal reflection. */
MLT_FN int refract_local(float3 wo, float3 h, float eta, float3* wi) {
    float c = dot(wo, h);
    float inv = 1.0f / eta;
    float sin2t = inv * inv * fmax(0.0f, 1.0f - c * c);
    if (sin2t >= 1.0f) return 0;
    float ct = sqrt(1.0f - sin2t);
    *wi = wo * (-inv) + h * (inv * c - ct);
    return 1;
}

#if defined(__OPENCL_VERSION__) && !defined(HAS_TRANSMISSION)
/* Specialised program for a scene without transmission: the lobe compiles away. */
MLT_FN int bsdf_has_transmission(const BsdfParams* p) { return 0; }
#else
MLT_FN int bsdf_has_transmission(const BsdfParams* p) { return p->transmission > 0.0f && p->metallic < 1.0f; }
#endif
MLT_FN int bsdf_is_solid(const BsdfParams* p) { return bsdf_has_transmission(p) && !p->thin; }

/* max3 of fresnel_dielectric from the dielectric f0: Schlick's curve rises
 * with f0 in every channel, so its largest channel is the one of max3(f0). */
MLT_FN float fresnel_max(float m0, float c, float eta) {
    if (eta < 1.0f) {
        float sin2t = (1.0f - c * c) / (eta * eta);
        if (sin2t >= 1.0f) return 1.0f;
        c = sqrt(1.0f - sin2t);
    }
    float k = 1.0f - clamp(c, 0.0f, 1.0f);
    float k5 = (k * k) * (k * k) * k;
    return m0 + (1.0f - m0) * k5;
}

/* Lobe selection probabilities: diffuse, reflection, transmission, from fm =
 * fresnel_max at the outgoing cosine. Driven by the Fresnel weight at the
 * normal so a glass picks reflect with ~F; every lobe that exists keeps at
 * least 10%/n so none starves (sampling stays valid). A smooth surface with
 * no diffuse lobe (glass, a mirror) picks by the Fresnel weight exactly, as
 * the peers' dielectrics do: its lobes are deltas about the shading normal,
 * so fm is their Fresnel and each lobe's probability is positive wherever
 * its throughput is; the weights are then the lobes' colours alone (a clear
 * glass refracts with weight 1/eta^2 instead of (1-F)/(0.9(1-F)+0.05)/eta^2). */
MLT_FN float3 bsdf_lobe_probs_fm(const BsdfParams* p, float fm) {
    float m = p->metallic, t = p->transmission;
    float fd = p->specular * fm;
    float wd = (1.0f - m) * (1.0f - t) * (1.0f - fd);
    float ws = (1.0f - m) * fd + m;
    float wt = (1.0f - m) * t * (1.0f - fd);
    int ed = (1.0f - m) * (1.0f - t) > 0.0f;
    int es = (1.0f - m) * p->specular > 0.0f || m > 0.0f;
    int et = bsdf_has_transmission(p);
    if (!et) { wt = 0.0f; wd = (1.0f - m) * (1.0f - fd); }
    int n = ed + es + et;
    float sum = wd + ws + wt;
    if (n == 0) return make_float3(0.0f, 0.0f, 0.0f);
    if (p->delta && !ed && sum > 0.0f) return make_float3(0.0f, ws, wt) * (1.0f / sum);
    float3 pr = sum > 0.0f ? make_float3(wd, ws, wt) * (0.9f / sum) : make_float3(0.0f, 0.0f, 0.0f);
    float fl = n == 1 ? 0.1f : (n == 2 ? 0.05f : 0.1f / 3.0f);
    return pr + make_float3((float)ed, (float)es, (float)et) * fl;
}
MLT_FN float3 bsdf_lobe_probs(const BsdfParams* p, float cos_o, float eta) {
    return bsdf_lobe_probs_fm(p, fresnel_max(max3(dielectric_f0(p)), cos_o, eta));
}

/* Flip to the wo side; eta = n(far side) / n(wo side). */
MLT_FN float bsdf_orient(const BsdfParams* p, float3* wo, float3* wi) {
    float eta = p->ior;
    if (wo->z < 0.0f) {
        *wo = make_float3(wo->x, wo->y, -wo->z);
        *wi = make_float3(wi->x, wi->y, -wi->z);
        if (bsdf_is_solid(p)) eta = 1.0f / p->ior;
    }
    return eta;
}

/* Half vector of a solid refraction pair (wo.z > 0 after orientation), facing +z. */
MLT_FN float3 refraction_half(float3 wo, float3 wi, float eta) {
    float3 h = normalize(wo + wi * eta);
    return h.z < 0.0f ? -h : h;
}

/* Non-delta part of f(wo, wi). */
MLT_FN float3 bsdf_eval(const BsdfParams* p, float3 wo, float3 wi) {
    float eta = bsdf_orient(p, &wo, &wi);
    float3 zero = make_float3(0.0f, 0.0f, 0.0f);
    if (wo.z <= 0.0f || wi.z == 0.0f) return zero;
    float m = p->metallic, t = p->transmission, a = p->alpha;
    if (wi.z > 0.0f) {
        float3 h = normalize(wo + wi);
        float oh = dot(wo, h);
        float3 fd = fresnel_dielectric(p, oh, eta);
        float fdm = p->specular * max3(fd);
        float3 f = p->base * ((1.0f - m) * (1.0f - t) * (1.0f - fdm) * MLT_INV_PI);
        if (!p->delta) {
            float3 fc = schlick3(p->base, oh);
            float mf = ggx_d(h, a) * ggx_g2(wo, wi, a) / (4.0f * wo.z * wi.z);
            f += (fd * ((1.0f - m) * p->specular) + fc * m) * mf;
        }
        return f;
    }
    if (!bsdf_has_transmission(p) || p->delta) return zero;
    float3 wl = make_float3(wi.x, wi.y, -wi.z);
    if (p->thin) {
        float3 h = normalize(wo + wl);
        float fdm = p->specular * max3(fresnel_dielectric(p, dot(wo, h), eta));
        float mf = ggx_d(h, a) * ggx_g2(wo, wl, a) / (4.0f * wo.z * wl.z);
        return p->base * ((1.0f - m) * t * (1.0f - fdm) * mf);
    }
    float3 h = refraction_half(wo, wi, eta);
    float oh = dot(wo, h), ih = dot(wi, h);
    if (oh <= 0.0f || ih >= 0.0f) return zero;
    float fdm = p->specular * max3(fresnel_dielectric(p, oh, eta));
    float den = oh + eta * ih;
    float mf = fabs(ih) * oh * ggx_d(h, a) * ggx_g2(wo, wl, a) / (wo.z * fabs(wi.z) * den * den);
    return p->base * ((1.0f - m) * t * (1.0f - fdm) * mf);
}

/* Solid-angle pdf of bsdf_sample producing wi (non-delta lobes only). */
MLT_FN float bsdf_pdf(const BsdfParams* p, float3 wo, float3 wi) {
    float eta = bsdf_orient(p, &wo, &wi);
    if (wo.z <= 0.0f || wi.z == 0.0f) return 0.0f;
    float3 pr = bsdf_lobe_probs(p, wo.z, eta);
    float a = p->alpha;
    if (wi.z > 0.0f) {
        float pdf = pr.x * wi.z * MLT_INV_PI;
        if (!p->delta) {
            float3 h = normalize(wo + wi);
            pdf += pr.y * ggx_pdf_visible(wo, h, a) / (4.0f * dot(wo, h));
        }
        return pdf;
    }
    if (!bsdf_has_transmission(p) || p->delta) return 0.0f;
    if (p->thin) {
        float3 wl = make_float3(wi.x, wi.y, -wi.z);
        float3 h = normalize(wo + wl);
        return pr.z * ggx_pdf_visible(wo, h, a) / (4.0f * dot(wo, h));
    }
    float3 h = refraction_half(wo, wi, eta);
    float oh = dot(wo, h), ih = dot(wi, h);
    if (oh <= 0.0f || ih >= 0.0f) return 0.0f;
    float den = oh + eta * ih;
    return pr.z * ggx_pdf_visible(wo, h, a) * eta * eta * fabs(ih) / (den * den);
}

/* f(wo, wi) with the pdfs of sampling wi from wo (fwd) and wo from wi
 * (rev): bsdf_eval and two bsdf_pdf calls in one, sharing the half vector,
 * D, the masking terms and the Fresnel factor for reflection (bidirectional
 * methods need all three at every connection). Transmission: the three calls. */
MLT_FN float3 bsdf_eval_pdfs(const BsdfParams* p, float3 wo_in, float3 wi_in, float* fwd, float* rev) {
    float3 wo = wo_in, wi = wi_in;
    float eta = bsdf_orient(p, &wo, &wi);
    float3 zero = make_float3(0.0f, 0.0f, 0.0f);
    *fwd = *rev = 0.0f;
    if (wo.z <= 0.0f || wi.z == 0.0f) return zero;
    if (wi.z < 0.0f) {
        *fwd = bsdf_pdf(p, wo_in, wi_in);
        *rev = bsdf_pdf(p, wi_in, wo_in);
        return bsdf_eval(p, wo_in, wi_in);
    }
    float m = p->metallic, t = p->transmission, a = p->alpha;
    float3 h = normalize(wo + wi);
    float oh = dot(wo, h);
    float3 f0 = dielectric_f0(p);
    float m0 = max3(f0);
    float3 fd = eta < 1.0f ? fresnel_dielectric(p, oh, eta) : schlick3(f0, oh);
    float fdm = p->specular * max3(fd);
    float3 f = p->base * ((1.0f - m) * (1.0f - t) * (1.0f - fdm) * MLT_INV_PI);
    float3 po = bsdf_lobe_probs_fm(p, fresnel_max(m0, wo.z, eta)), pi = bsdf_lobe_probs_fm(p, fresnel_max(m0, wi.z, eta));
    float pf = po.x * wi.z * MLT_INV_PI, pr = pi.x * wo.z * MLT_INV_PI;
    if (!p->delta) {
        float d = ggx_d(h, a), lo = ggx_lambda(wo, a), li = ggx_lambda(wi, a);
        float3 fc = schlick3(p->base, oh);
        /* ggx_pdf_visible(w, h) / (4 w.h) = D / (4 w.z (1 + Lambda(w))); one reciprocal for the three quotients */
        float A = wo.z * (1.0f + lo), B = wi.z * (1.0f + li), C = (1.0f + lo + li) * wo.z * wi.z;
        float q = 0.25f * d / (A * B * C);
        f += (fd * ((1.0f - m) * p->specular) + fc * m) * (q * A * B);
        pf += po.y * (q * B * C);
        pr += pi.y * (q * A * C);
    }
    *fwd = pf;
    *rev = pr;
    return f;
}

/* Sample wi from (u_lobe, u1, u2); with_rev: also the reverse pdf. */
MLT_FN BsdfSample bsdf_sample_impl(const BsdfParams* p, float3 wo_in, float u_lobe, float u1, float u2, int with_rev) {
    BsdfSample s;
    s.wi = make_float3(0.0f, 0.0f, 1.0f);
    s.weight = make_float3(0.0f, 0.0f, 0.0f);
    s.pdf = 0.0f;
    s.pdf_rev = 0.0f;
    s.eta2 = 1.0f;
    s.is_delta = 0;
    s.valid = 0;
    float flip = wo_in.z < 0.0f ? -1.0f : 1.0f;
    float3 dummy = wo_in;
    float3 wo = wo_in;
    float eta = bsdf_orient(p, &wo, &dummy);
    if (wo.z <= 0.0f) return s;
    float3 pr = bsdf_lobe_probs(p, wo.z, eta);
    float m = p->metallic, t = p->transmission, a = p->alpha;
    float3 wi;
    if (u_lobe < pr.x) {
        wi = sample_cosine_hemisphere(u1, u2);
    } else if (u_lobe < pr.x + pr.y) {
        if (p->delta) {
            float3 fd = fresnel_dielectric(p, wo.z, eta);
            float3 fc = schlick3(p->base, wo.z);
            s.wi = make_float3(-wo.x, -wo.y, wo.z * flip);
            s.weight = (fd * ((1.0f - m) * p->specular) + fc * m) / pr.y;
            s.pdf = pr.y;
            s.is_delta = 1;
            s.valid = 1;
            return s;
        }
        float3 h = ggx_sample_vndf(wo, a, u1, u2);
        wi = reflect_local(wo, h);
        if (wi.z <= 0.0f) return s;
    } else {
        if (pr.z <= 0.0f) return s;
        if (p->delta) {
            float fdm = p->specular * max3(fresnel_dielectric(p, wo.z, eta));
            float scale = (1.0f - m) * t * (1.0f - fdm) / pr.z;
            if (p->thin) {
                wi = -wo;
            } else {
                if (!refract_local(wo, make_float3(0.0f, 0.0f, 1.0f), eta, &wi)) return s;
                scale /= eta * eta;
                s.eta2 = eta * eta;
            }
            s.wi = make_float3(wi.x, wi.y, wi.z * flip);
            s.weight = p->base * scale;
            s.pdf = pr.z;
            s.is_delta = 1;
            s.valid = 1;
            return s;
        }
        float3 h = ggx_sample_vndf(wo, a, u1, u2);
        if (p->thin) {
            float3 wr = reflect_local(wo, h);
            if (wr.z <= 0.0f) return s;
            wi = make_float3(wr.x, wr.y, -wr.z);
        } else {
            if (!refract_local(wo, h, eta, &wi) || wi.z >= 0.0f) return s;
            s.eta2 = eta * eta;  /* bsdf_eval's btdf holds 1/eta^2 (Walter et al. 2007 eq. 21 for radiance) */
        }
    }
    wi = make_float3(wi.x, wi.y, wi.z * flip);
    float3 wo_f = make_float3(wo.x, wo.y, wo.z * flip);
    float pdf, pdf_rev = 0.0f;
    float3 f;
    if (with_rev) {
        f = bsdf_eval_pdfs(p, wo_f, wi, &pdf, &pdf_rev);
        if (!(pdf > 0.0f)) return s;
    } else {
        pdf = bsdf_pdf(p, wo_f, wi);
        if (!(pdf > 0.0f)) return s;
        f = bsdf_eval(p, wo_f, wi);
    }
    s.wi = wi;
    s.pdf = pdf;
    s.pdf_rev = pdf_rev;
    s.weight = f * (fabs(wi.z) / pdf);
    s.valid = 1;
    return s;
}

/* The delta lobe of a smooth surface (p->delta) for wo (local): its
 * throughput (what bsdf_sample's weight is before the division by the lobe
 * probability, radiance scale 1/eta^2 included) and direction *wi; transmit
 * picks refraction (the thin sheet: straight through) over reflection. 0 if
 * the lobe does not exist, or under total internal reflection. Lens
 * perturbations retrace a path's specular vertices with it. */
MLT_FN float3 bsdf_delta(const BsdfParams* p, float3 wo_in, int transmit, float3* wi_out) {
    float3 zero = make_float3(0.0f, 0.0f, 0.0f);
    float flip = wo_in.z < 0.0f ? -1.0f : 1.0f;
    float3 dummy = wo_in, wo = wo_in;
    float eta = bsdf_orient(p, &wo, &dummy);
    if (!p->delta || wo.z <= 0.0f) return zero;
    float m = p->metallic, t = p->transmission;
    if (!transmit) {
        if (!((1.0f - m) * p->specular > 0.0f || m > 0.0f)) return zero;
        float3 fd = fresnel_dielectric(p, wo.z, eta);
        float3 fc = schlick3(p->base, wo.z);
        *wi_out = make_float3(-wo.x, -wo.y, wo.z * flip);
        return fd * ((1.0f - m) * p->specular) + fc * m;
    }
    if (!bsdf_has_transmission(p)) return zero;
    float fdm = p->specular * max3(fresnel_dielectric(p, wo.z, eta));
    float scale = (1.0f - m) * t * (1.0f - fdm);
    float3 wi;
    if (p->thin) {
        wi = -wo;
    } else {
        if (!refract_local(wo, make_float3(0.0f, 0.0f, 1.0f), eta, &wi)) return zero;
        scale /= eta * eta;
    }
    *wi_out = make_float3(wi.x, wi.y, wi.z * flip);
    return p->base * scale;
}

MLT_FN BsdfSample bsdf_sample(const BsdfParams* p, float3 wo, float u_lobe, float u1, float u2) {
    return bsdf_sample_impl(p, wo, u_lobe, u1, u2, 0);
}
/* For bidirectional walks: pdf_rev set as bsdf_pdf(wi, wo) would. */
MLT_FN BsdfSample bsdf_sample_bidir(const BsdfParams* p, float3 wo, float u_lobe, float u1, float u2) {
    return bsdf_sample_impl(p, wo, u_lobe, u1, u2, 1);
}

MLT_END
#endif
