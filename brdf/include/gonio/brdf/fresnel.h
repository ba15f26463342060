// Fresnel reflectance for the microfacet models, as a function of c = cos θ_d = ω_i · ĥ,
// the cosine of the angle between the light and the microfacet normal.
//
// Schlick (C. Schlick, "An inexpensive BRDF model for physically-based rendering",
// Computer Graphics Forum 13(3), 1994):
//   F = F0 + (1 − F0)(1 − c)^5
//
// Exact, unpolarised, for a dielectric of relative index η = n_t / n_i (Cook & Torrance
// 1982; Walter et al. 2007, eq. 22):
//   g = √(η² − 1 + c²),
//   F = ½ ((g − c)/(g + c))² · (1 + ((c(g + c) − 1)/(c(g − c) + 1))²),
//   F = 1 where η² − 1 + c² <= 0 (total internal reflection, only for η < 1).
//
// Exact, unpolarised, for a conductor of complex index η = n + ik (the closed form of the
// Fresnel equations for a complex index, e.g. Pharr, Jakob & Humphreys, Physically Based
// Rendering, 3rd ed., §8.2.1), with s² = 1 − c²:
//   a² + b² = √((n² − k² − s²)² + 4n²k²),   a = √((a² + b² + n² − k² − s²)/2),
//   R_s = (a² + b² − 2ac + c²) / (a² + b² + 2ac + c²),
//   R_p = R_s (c²(a² + b²) − 2acs² + s⁴) / (c²(a² + b²) + 2acs² + s⁴),
//   F = (R_s + R_p)/2.
// Computed as F = R_s · P/(P + Q), where R_p = R_s (P − Q)/(P + Q) with P = c²(a² + b²) + s⁴
// and Q = 2acs², that is with one division for R_s and R_p together instead of two (and
// without the difference P − Q): the fitter evaluates it, and its Jet, once per sample.
//
// All three lie in [0, 1] on their domains. Square roots go through sqrt_pos, so a Jet
// derivative stays finite where an argument reaches zero (k = 0 with n = sin θ).
#pragma once

#include <vector>

#include "gonio/brdf/internal/math.h"
#include "gonio/brdf/parameter.h"

namespace gonio::brdf {

template <typename T, typename C>
internal::Common<T, C> fresnel_schlick(const T& f0, const C& c) {
  const C m = 1.0 - c;
  const C m2 = m * m;
  return f0 + (1.0 - f0) * (m2 * m2 * m);
}

template <typename T, typename C>
internal::Common<T, C> fresnel_dielectric(const T& eta, const C& c) {
  using R = internal::Common<T, C>;
  const R g2 = eta * eta - 1.0 + c * c;
  if (!(value_of(g2) > 0.0)) return R(1.0);
  const R g = internal::sqrt_pos(g2);
  const R a = (g - c) / (g + c);
  const R b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
  return 0.5 * a * a * (1.0 + b * b);
}

template <typename T, typename C>
internal::Common<T, C> fresnel_conductor(const T& n, const T& k, const C& c) {
  using R = internal::Common<T, C>;
  const C c2 = c * c;
  const C s2 = 1.0 - c2;
  const R t = n * n - k * k - s2;
  const R a2b2 = internal::sqrt_pos(R(t * t + 4.0 * n * n * k * k));
  const R a = internal::sqrt_pos(R(0.5 * (a2b2 + t)));
  const R ac2 = 2.0 * a * c;
  const R s_plus = a2b2 + c2;
  const R p = c2 * a2b2 + s2 * s2;
  return (s_plus - ac2) * p / ((s_plus + ac2) * (p + ac2 * s2));
}

// Fresnel terms as parameter policies of CookTorrance (cook_torrance.h): the parameters they
// add after the distribution's, the suffix they add to the component name, and F.
struct NoFresnel {  // F = 1: the specular scale absorbs a constant reflectance
  static constexpr int kNumParameters = 0;
  static constexpr const char* kSuffix = "";
  static std::vector<ParameterSpec> parameters();
  template <typename T, typename C>
  static internal::Common<T, C> eval(const T* /*params*/, const C& /*c*/) {
    return internal::Common<T, C>(1.0);
  }
};

struct SchlickFresnel {
  static constexpr int kNumParameters = 1;  // f0
  static constexpr const char* kSuffix = "_schlick";
  static std::vector<ParameterSpec> parameters();
  template <typename T, typename C>
  static internal::Common<T, C> eval(const T* params, const C& c) {
    return fresnel_schlick(params[0], c);
  }
};

struct DielectricFresnel {
  static constexpr int kNumParameters = 1;  // eta
  static constexpr const char* kSuffix = "_dielectric";
  static std::vector<ParameterSpec> parameters();
  template <typename T, typename C>
  static internal::Common<T, C> eval(const T* params, const C& c) {
    return fresnel_dielectric(params[0], c);
  }
};

struct ConductorFresnel {
  static constexpr int kNumParameters = 2;  // n, k
  static constexpr const char* kSuffix = "_conductor";
  static std::vector<ParameterSpec> parameters();
  template <typename T, typename C>
  static internal::Common<T, C> eval(const T* params, const C& c) {
    return fresnel_conductor(params[0], params[1], c);
  }
};

}  // namespace gonio::brdf
