// The isotropic microfacet lobes of cook_torrance.h with hand-written derivatives, for the
// fitter's analytic path (fitter_analytic.h): GGX and Beckmann, each with F = 1, Schlick's,
// the exact dielectric or the exact conductor Fresnel term, i.e. the factory's "ggx",
// "ggx_schlick", "ggx_dielectric", "ggx_conductor", "beckmann", "beckmann_schlick",
// "beckmann_dielectric" and "beckmann_conductor". A lobe's parameters q are the template's,
// in its order: (k_s, α), then f0 | η | n, k.
//
// What depends on the directions only is computed once per data set (MicrofacetTerms):
// sin²θ_h, cos²θ_h, tan²θ_h and 1/cos⁴θ_h of the half vector, each direction's c_v = cos θ_v
// and s_v = v_x² + v_y² (= sin²θ_v), and cos θ_d = ω_i · ĥ, computed as cook_torrance.h does
// (dot(ω_i, h)/|h|, bit for bit, so that F is the template's F). With A = α²:
//
//   m = ¼ k_s · F(cos θ_d) · D · g_i · g_o,   g_v = G1(ω_v)/c_v     (cook_torrance.h)
//   ∂m/∂k_s = ¼ F D g_i g_o
//   ∂m/∂α   = m · (∂log D/∂α + ∂log g_i/∂α + ∂log g_o/∂α)
//   ∂m/∂f   = ¼ k_s D g_i g_o · ∂F/∂f   for each Fresnel parameter f
//
// GGX (Walter et al. 2007, eq. 33 and 34; microfacet.h), in ĥ = h/|h|:
//   D = A / (π (sin²θ_h + A cos²θ_h)²),   g_v = 2/(c_v + S_v),   S_v = √(c_v² + A s_v)
//   ∂log D/∂α   = (2/α)(sin²θ_h − A cos²θ_h)/(sin²θ_h + A cos²θ_h)
//   ∂log g_v/∂α = −α s_v / (S_v (c_v + S_v))
// (the template's (h·h)²/(π A q²), q = (h_x² + h_y²)/A + h_z², with numerator and
// denominator divided by (h·h)²).
//
// Beckmann (Walter et al. 2007, eq. 25, with the exact Smith Λ of their §5.1; microfacet.h):
//   D = exp(−e) / (π A cos⁴θ_h),  e = tan²θ_h / A;  an exact 0, with zero derivatives, where
//       e > −kMinExponent (700) or h_z² <= 1e-150, as the template (tan²θ_h is +∞ there)
//   ∂log D/∂α = −2/α + 2 tan²θ_h/α³ = (2e − 2)/α
//   g_v = 1/(c_v + cΛ_v),  cΛ = −c·erfc(a)/2 + r·e^{−a²}/(2√π),  r = α√s_v,  a = c/r,
//       and g_v = 1/c_v exactly where 36 r² < c² (the template's branch: Λ < 10⁻¹⁷ there)
//   d(cΛ)/dr = e^{−a²}/(2√π): the erfc term gives −a² e^{−a²}/√π (erfc′(a) = −2e^{−a²}/√π,
//       da/dr = −a/r), the other e^{−a²}/(2√π) + a² e^{−a²}/√π; with dr/dα = r/α,
//   ∂log g_v/∂α = −g_v · r e^{−a²} / (2√π α),  0 on the branch g_v = 1/c_v.
//
// Fresnel (fresnel.h): Schlick's F = f0 + (1 − f0)(1 − c)^5 with ∂F/∂f0 = 1 − (1 − c)^5 in
// closed form; the dielectric's and the conductor's F with their derivatives in η, or n and
// k, from fresnel.h's own functions over a ceres::Jet of 1 or 2 with cos θ_d a double: the
// template's expressions (so the same values) with exact derivatives, for a few dozen flops.
//
// The values are the template's expressions regrouped (within a few ulps: Beckmann's
// exponent e is tan²θ_h/A here, ((h_x/α)² + (h_y/α)²)/h_z² there, so exp(−e) agrees to
// about e ulps); the tests compare them, and the derivatives with the template's Jets
// (tests/brdf/fit/fitter_analytic_test.cc).
#pragma once

#include <ceres/jet.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "gonio/brdf/fresnel.h"
#include "gonio/brdf/internal/math.h"

namespace gonio::brdf::internal {

// The per-sample terms of a microfacet lobe (isotropic, in the sample's frame).
struct MicrofacetTerms {
  double above;       // 1 when both directions are above the horizon, 0 otherwise
  double sin2_h;      // sin²θ_h = (h_x² + h_y²)/(h·h)
  double cos2_h;      // cos²θ_h = h_z²/(h·h)
  double tan2_h;      // tan²θ_h = (h_x² + h_y²)/h_z², +∞ where h_z² <= 1e-150
  double inv_cos4_h;  // 1/cos⁴θ_h = (h·h)²/h_z⁴, as microfacet.h's Beckmann::d
  double ci, si;      // cos θ_i and ω_i,x² + ω_i,y²
  double co, so;      // the same of ω_o
  double cos_d;       // cos θ_d = ω_i · h/|h|, as cook_torrance.h
  double wix, wiy;    // ω_i's x and y, turned into the frame of an anisotropic lobe
  double wox, woy;    // (fitter_microfacet_aniso.h)
};

// cos φ and sin φ of an anisotropic lobe's angle φ (degrees). Every sample of an evaluation
// has the same φ, so each thread keeps the last one: a sin and a cos per sample were a seventh
// of the time of an anisotropic fit on 10⁴ samples.
inline void lobe_angle_cos_sin(double angle_deg, double* c, double* s) {
  struct Last {
    double deg = 0, c = 1, s = 0;
  };
  static thread_local Last last;
  if (angle_deg != last.deg) {
    const double angle = angle_deg * kDegToRad;
    last = {angle_deg, std::cos(angle), std::sin(angle)};
  }
  *c = last.c;
  *s = last.s;
}

enum class MicrofacetDistribution { kGgx, kBeckmann };
enum class FresnelTerm { kNone, kSchlick, kDielectric, kConductor };

constexpr int fresnel_parameters(FresnelTerm f) {
  return f == FresnelTerm::kNone ? 0 : f == FresnelTerm::kConductor ? 2 : 1;
}

// F at cos θ_d = c, the Fresnel parameters f (fresnel.h's functions, as the template calls them).
template <FresnelTerm kF>
double fresnel_value(const double* f, double c) {
  if constexpr (kF == FresnelTerm::kNone)
    return 1.0;
  else if constexpr (kF == FresnelTerm::kSchlick)
    return fresnel_schlick(f[0], c);
  else if constexpr (kF == FresnelTerm::kDielectric)
    return fresnel_dielectric(f[0], c);
  else
    return fresnel_conductor(f[0], f[1], c);
}

// The same with ∂F/∂f in df (fresnel_parameters(kF) values).
template <FresnelTerm kF>
double fresnel_and_gradient(const double* f, double c, double* df) {
  if constexpr (kF == FresnelTerm::kNone) {
    return 1.0;
  } else if constexpr (kF == FresnelTerm::kSchlick) {
    const double m = 1.0 - c, m2 = m * m;
    df[0] = 1.0 - m2 * m2 * m;
    return fresnel_schlick(f[0], c);
  } else if constexpr (kF == FresnelTerm::kDielectric) {
    using J = ceres::Jet<double, 1>;
    const J v = fresnel_dielectric(J(f[0], 0), c);
    df[0] = v.v[0];
    return v.a;
  } else {
    using J = ceres::Jet<double, 2>;
    const J v = fresnel_conductor(J(f[0], 0), J(f[1], 1), c);
    df[0] = v.v[0];
    df[1] = v.v[1];
    return v.a;
  }
}

// GGX's D g_i g_o at roughness a.
inline double ggx_dg(double a, const MicrofacetTerms& t) {
  const double A = a * a;
  const double w = t.sin2_h + A * t.cos2_h;
  return A * kInvPi / (w * w) * (2.0 / (t.ci + std::sqrt(t.ci * t.ci + A * t.si))) *
         (2.0 / (t.co + std::sqrt(t.co * t.co + A * t.so)));
}

// The same with ∂log(D g_i g_o)/∂α in *dlog.
inline double ggx_dg_and_dlog(double a, const MicrofacetTerms& t, double* dlog) {
  const double A = a * a;
  const double w = t.sin2_h + A * t.cos2_h;
  const double si = std::sqrt(t.ci * t.ci + A * t.si), so = std::sqrt(t.co * t.co + A * t.so);
  const double gi = 2.0 / (t.ci + si), go = 2.0 / (t.co + so);
  // Each g_v's −α s_v / (S_v (c_v + S_v)), with 1/(c_v + S_v) = g_v/2.
  *dlog = (2.0 / a) * ((t.sin2_h - A * t.cos2_h) / w) - 0.5 * a * (t.si * gi / si + t.so * go / so);
  return A * kInvPi / (w * w) * gi * go;
}

// Beckmann's G1/cos θ_v for a direction of cosine c and s = sin²θ_v, at roughness a, with
// ∂log(G1/c)/∂α in *dlog (microfacet.h's branches).
inline double beckmann_g1_over_cos(double a, double c, double s, double* dlog) {
  const double r2 = a * a * s;
  if (r2 * 36.0 < c * c) {
    *dlog = 0.0;
    return 1.0 / c;
  }
  constexpr double k = 0.5 * std::numbers::inv_sqrtpi;
  const double r = sqrt_pos(r2);
  const double x = c / r;
  const double e = std::exp(-x * x);
  const double g = 1.0 / (c + (-0.5 * c * std::erfc(x) + r * e * k));
  *dlog = -g * r * e * k / a;
  return g;
}

// Beckmann's D g_i g_o at roughness a, with ∂log(D g_i g_o)/∂α in *dlog (0 where D is 0).
inline double beckmann_dg_and_dlog(double a, const MicrofacetTerms& t, double* dlog) {
  const double A = a * a;
  const double e = t.tan2_h / A;
  if (e > -kMinExponent) {  // also h_z² <= 1e-150, where tan2_h is +∞
    *dlog = 0.0;
    return 0.0;
  }
  double dlog_i = 0, dlog_o = 0;
  const double d = t.inv_cos4_h * kInvPi / A * std::exp(-e);
  const double g =
      beckmann_g1_over_cos(a, t.ci, t.si, &dlog_i) * beckmann_g1_over_cos(a, t.co, t.so, &dlog_o);
  *dlog = (2.0 * e - 2.0) / a + dlog_i + dlog_o;
  return d * g;
}

template <MicrofacetDistribution kD>
double dg_value(double a, const MicrofacetTerms& t) {
  if constexpr (kD == MicrofacetDistribution::kGgx) {
    return ggx_dg(a, t);
  } else {
    double unused = 0;
    return beckmann_dg_and_dlog(a, t, &unused);
  }
}

template <MicrofacetDistribution kD>
double dg_and_dlog(double a, const MicrofacetTerms& t, double* dlog) {
  if constexpr (kD == MicrofacetDistribution::kGgx)
    return ggx_dg_and_dlog(a, t, dlog);
  else
    return beckmann_dg_and_dlog(a, t, dlog);
}

// One lobe, q = (k_s, α, Fresnel parameters): ¼ k_s F D g_i g_o in the template's order.
template <MicrofacetDistribution kD, FresnelTerm kF>
struct MicrofacetLobe {
  static constexpr int kNumParameters = 2 + fresnel_parameters(kF);

  static double value(const double* q, const MicrofacetTerms& t) {
    return 0.25 * q[0] * fresnel_value<kF>(q + 2, t.cos_d) * dg_value<kD>(q[1], t);
  }

  // The value, with ∂m/∂q in g (kNumParameters values).
  static double value_and_gradient(const double* q, const MicrofacetTerms& t, double* g) {
    double dlog = 0, df[2] = {0, 0};
    const double dg = dg_and_dlog<kD>(q[1], t, &dlog);
    const double f = fresnel_and_gradient<kF>(q + 2, t.cos_d, df);
    const double m = 0.25 * q[0] * f * dg;
    g[0] = 0.25 * f * dg;
    g[1] = m * dlog;
    for (int j = 0; j < fresnel_parameters(kF); ++j)
      g[2 + j] = 0.25 * q[0] * dg * df[j];
    return m;
  }
};

}  // namespace gonio::brdf::internal
