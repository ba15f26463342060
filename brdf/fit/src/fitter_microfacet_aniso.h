// The anisotropic microfacet lobes of cook_torrance.h with hand-written derivatives, for the
// fitter's analytic path (fitter_analytic.h): GGX and Beckmann with each Fresnel term, the
// factory's "ggx_aniso", "ggx_aniso_schlick", ..., "beckmann_aniso_conductor". A lobe's
// parameters q are the template's, in its order: (k_s, α_x, α_y, φ in degrees), then
// f0 | η | n, k.
//
// The lobe's frame turns with φ, so only the directions' x and y are per-sample terms
// (MicrofacetTerms::wix, ...; cos θ_d does not depend on the frame); each evaluation turns
// them as the template does (internal::to_lobe_frame, R_z(−φ)): v′ = (cos φ v_x + sin φ v_y,
// cos φ v_y − sin φ v_x, v_z), and h = ω_i′ + ω_o′, so that the values are the template's
// expressions in its order. With k = π/180, ∂v′_x/∂φ = k v′_y and ∂v′_y/∂φ = −k v′_x.
// With Q = (h_x/α_x)² + (h_y/α_y)² (h in the lobe frame) and its gradient in (α_x, α_y, φ)
//   ∇Q = (−2h_x²/α_x³, −2h_y²/α_y³, 2k h_x h_y (1/α_x² − 1/α_y²)),
// and for a direction v (c = v_z) r² = (α_x v′_x)² + (α_y v′_y)², with
//   ∇r² = (2α_x v′_x², 2α_y v′_y², 2k v′_x v′_y (α_x² − α_y²)):
//
// GGX (Walter et al. 2007, eq. 33 and 34, anisotropic form of Heitz 2014; microfacet.h):
//   D = (h·h)² / (π α_x α_y q²),  q = Q + h_z²          ∇log D = −(1/α_x, 1/α_y, 0) − (2/q) ∇Q
//   g_v = 2/(c + S),  S = √(c² + r²)                    ∇log g_v = −∇r² / (2S (c + S))
// Beckmann (Walter et al. 2007, eq. 25, Heitz 2014; microfacet.h):
//   D = (h·h)²/(π α_x α_y h_z⁴) · exp(−e),  e = Q/h_z²   ∇log D = −(1/α_x, 1/α_y, 0) − ∇Q/h_z²
//     (an exact 0 with zero derivatives where e > 700 or h_z² <= 1e-150, as the template)
//   g_v = 1/(c + cΛ), cΛ as in fitter_microfacet.h       ∇log g_v = −g_v e^{−a²}/(2√π) · ∇r²/(2r)
//     (d(cΛ)/dr = e^{−a²}/(2√π), fitter_microfacet.h; 0 on the branch 36 r² < c², g_v = 1/c)
// and m = ¼ k_s F D g_i g_o, ∂m/∂(α_x, α_y, φ) = m ∇log(D g_i g_o), the Fresnel part as for the
// isotropic lobes.
#pragma once

#include <cmath>
#include <numbers>

#include "fitter_microfacet.h"
#include "gonio/brdf/internal/math.h"

namespace gonio::brdf::internal {

// ω_i, ω_o and h = ω_i′ + ω_o′ in the lobe's frame (x and y; the z are the sample's).
struct LobeFrame {
  double ix, iy, ox, oy, hx, hy;
};

inline LobeFrame lobe_frame(double angle_deg, const MicrofacetTerms& t) {
  double ca = 1, sa = 0;
  lobe_angle_cos_sin(angle_deg, &ca, &sa);
  LobeFrame f;
  f.ix = ca * t.wix + sa * t.wiy;
  f.iy = ca * t.wiy - sa * t.wix;
  f.ox = ca * t.wox + sa * t.woy;
  f.oy = ca * t.woy - sa * t.wox;
  f.hx = f.ix + f.ox;
  f.hy = f.iy + f.oy;
  return f;
}

// ∇log D (kGrad) or nothing, for D of distribution kD at (α_x, α_y) and h = (hx, hy, hz);
// returns D.
template <MicrofacetDistribution kD, bool kGrad>
double aniso_d(double ax, double ay, double hx, double hy, double hz, double* grad) {
  const double hh = hx * hx + hy * hy + hz * hz;
  double factor = 0, d = 0;
  if constexpr (kD == MicrofacetDistribution::kGgx) {
    const double q = square(hx / ax) + square(hy / ay) + hz * hz;
    d = hh * hh * kInvPi / (ax * ay * q * q);
    factor = 2.0 / q;
  } else {
    const double hz2 = hz * hz;
    const double e = hz2 > 1e-150 ? (square(hx / ax) + square(hy / ay)) / hz2 : 0.0;
    if (!(hz2 > 1e-150) || e > -kMinExponent) {
      if constexpr (kGrad) grad[0] = grad[1] = grad[2] = 0.0;
      return 0.0;
    }
    d = (hh * hh / (hz2 * hz2)) * kInvPi / (ax * ay) * std::exp(-e);
    factor = 1.0 / hz2;
  }
  if constexpr (kGrad) {
    grad[0] = -1.0 / ax + factor * 2.0 * hx * hx / (ax * ax * ax);
    grad[1] = -1.0 / ay + factor * 2.0 * hy * hy / (ay * ay * ay);
    grad[2] = -factor * 2.0 * kDegToRad * hx * hy * (1.0 / (ax * ax) - 1.0 / (ay * ay));
  }
  return d;
}

// G1/c of distribution kD for a direction (vx, vy, c) in the lobe frame, with ∇log(G1/c)
// added to grad when kGrad.
template <MicrofacetDistribution kD, bool kGrad>
double aniso_g1_over_cos(double ax, double ay, double vx, double vy, double c, double* grad) {
  const double r2 = square(ax * vx) + square(ay * vy);
  double g = 0, scale = 0;  // ∇log g = scale · ∇r²
  if constexpr (kD == MicrofacetDistribution::kGgx) {
    const double s = std::sqrt(c * c + r2);
    g = 2.0 / (c + s);
    scale = -0.5 / (s * (c + s));
  } else {
    if (r2 * 36.0 < c * c) return 1.0 / c;
    constexpr double k = 0.5 * std::numbers::inv_sqrtpi;
    const double r = sqrt_pos(r2);
    const double x = c / r;
    const double e = std::exp(-x * x);
    g = 1.0 / (c + (-0.5 * c * std::erfc(x) + r * e * k));
    scale = -g * e * k / (2.0 * r);
  }
  if constexpr (kGrad) {
    grad[0] += scale * 2.0 * ax * vx * vx;
    grad[1] += scale * 2.0 * ay * vy * vy;
    grad[2] += scale * 2.0 * kDegToRad * vx * vy * (ax * ax - ay * ay);
  }
  return g;
}

// D g_i g_o at q = (k_s, α_x, α_y, φ), with ∇log(D g_i g_o) in (α_x, α_y, φ) when kGrad.
template <MicrofacetDistribution kD, bool kGrad>
double aniso_dg(const double* q, const MicrofacetTerms& t, double* grad) {
  const double ax = q[1], ay = q[2];
  const LobeFrame f = lobe_frame(q[3], t);
  const double d = aniso_d<kD, kGrad>(ax, ay, f.hx, f.hy, t.ci + t.co, grad);
  if (d == 0.0) return 0.0;  // Beckmann's exact zero (and its zero derivatives)
  return d * aniso_g1_over_cos<kD, kGrad>(ax, ay, f.ix, f.iy, t.ci, grad) *
         aniso_g1_over_cos<kD, kGrad>(ax, ay, f.ox, f.oy, t.co, grad);
}

// One anisotropic lobe, q = (k_s, α_x, α_y, φ, Fresnel parameters): ¼ k_s F D g_i g_o in the
// template's order.
template <MicrofacetDistribution kD, FresnelTerm kF>
struct AnisotropicMicrofacetLobe {
  static constexpr int kNumParameters = 4 + fresnel_parameters(kF);

  static double value(const double* q, const MicrofacetTerms& t) {
    double* none = nullptr;
    return 0.25 * q[0] * fresnel_value<kF>(q + 4, t.cos_d) * aniso_dg<kD, false>(q, t, none);
  }

  // The value, with ∂m/∂q in g (kNumParameters values).
  static double value_and_gradient(const double* q, const MicrofacetTerms& t, double* g) {
    double grad[3] = {0, 0, 0}, df[2] = {0, 0};
    const double dg = aniso_dg<kD, true>(q, t, grad);
    const double f = fresnel_and_gradient<kF>(q + 4, t.cos_d, df);
    const double m = 0.25 * q[0] * f * dg;
    g[0] = 0.25 * f * dg;
    for (int j = 0; j < 3; ++j)
      g[1 + j] = m * grad[j];
    for (int j = 0; j < fresnel_parameters(kF); ++j)
      g[4 + j] = 0.25 * q[0] * dg * df[j];
    return m;
  }
};

}  // namespace gonio::brdf::internal
