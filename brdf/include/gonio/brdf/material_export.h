// A fitted model for other programs: a MERL binary table, a Mitsuba 3 BSDF (XML) and a
// pbrt-v4 material (scene-file lines).
//
// MERL (merl.h): every isotropic model, sampled at the table's cell centres; a fit has one
// channel, so its values go into all three with MERL's per-channel scales. A model that is
// anisotropic at the fitted parameters is refused: the table has no φ_h axis.
//
// Renderers: only where the renderer has the same BRDF, term by term. What maps:
//
//   gonio component                 Mitsuba 3                         pbrt-v4
//   lambert (rho)                   diffuse, reflectance = rho        diffuse, reflectance = rho
//   ggx[_aniso] (F = 1)             roughconductor material="none"    conductor, eta 1, k 200
//                                                                     (F ≥ 0.9999: approximate)
//   ggx[_aniso]_conductor (n, k)    roughconductor eta = n, k = k     conductor eta = n, k = k
//   ggx[_aniso]_dielectric (eta)    roughconductor eta, k = 0         conductor eta, k = 0
//   ggx[_aniso]_schlick (f0)        roughconductor eta = 1,           conductor "reflectance" f0
//                                   k = 2√f0/√(1−f0) (approximate)    (the same n, k: approximate)
//   beckmann[_aniso]_*              roughconductor beckmann           refused: only
//                                   (approximate G1, < 0.35 %)        Trowbridge-Reitz
//   anything else (Phong, Blinn-Phong, Ward, Ashikhmin-Shirley, Lafortune, two lobes): refused.
//
// Facts used, from the renderers' sources and documentation:
// - Mitsuba 3 roughconductor: f = specular_reflectance · F_conductor(η, k) · D · G / (4 cos θ_i
//   cos θ_o) with Walter et al.'s GGX or Beckmann D in α (alpha, or alpha_u along the shape's
//   dP/du and alpha_v), and the separable Smith G = G1(ω_i) G1(ω_o) (microfacet.h,
//   MicrofacetDistribution::G), exact for GGX and Walter's rational fit (< 0.35 % relative
//   error) for Beckmann. material="none" gives F = 1. blendbsdf:
//   f = (1 − weight) f_0 + weight f_1.
// - pbrt-v4 conductor: Trowbridge-Reitz (GGX) only, α = roughness when remaproughness is false,
//   uroughness along dP/du; G = 1 / (1 + Λ(ω_o) + Λ(ω_i)), the height-correlated Smith form,
//   which is larger than the separable G1·G1 by the factor 1 + Λ_iΛ_o/(1 + Λ_i + Λ_o); no
//   scale factor; "reflectance" r stands for η = 1, k = 2√r/√(1−r) (r clamped to 0.9999).
//   mix: picks material 1 with probability amount, so the expected BRDF is
//   (1 − amount) f_0 + amount f_1.
// So a scale ks of a lobe goes into Mitsuba's specular_reflectance, and in pbrt-v4 into a
// mix with a black diffuse material (amount = ks, ks ≤ 1). Diffuse plus one lobe becomes a
// blend (Mitsuba) or a mix (pbrt) with weight ks and diffuse reflectance rho / (1 − ks),
// which needs rho + ks ≤ 1; Mitsuba's roughplastic and pbrt's coateddiffuse are not used:
// both couple the layers (the diffuse light passes the coating twice, weighted by 1 − F, and
// is reflected inside), so they are not "diffuse + lobe".
//
// Every export says in a comment of its output, and in `notes`, what is approximate and by
// how much (the largest difference in F or G over θ ≤ 80°, computed for these parameters).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "gonio/brdf/merl.h"
#include "gonio/brdf/model.h"
#include "gonio/common/error.h"

namespace gonio::brdf {

struct MaterialExport {
  std::string text;                // the file's contents
  std::vector<std::string> notes;  // what is approximate, one sentence each; empty if exact
};

// A MERL table of the model at params (the same values in the three channels); refuses an
// anisotropic model with the reason.
Result<MerlTable> export_merl_table(const Model& model, std::span<const double> params);
// The same, written to path.
Result<void> export_merl(const Model& model, std::span<const double> params,
                         const std::string& path);

// A Mitsuba 3 <bsdf> element with id `id`, ready to paste into a scene. Errors
// (kInvalidArgument) say which component has no Mitsuba counterpart and why.
Result<MaterialExport> export_mitsuba(const Model& model, std::span<const double> params,
                                      const std::string& id = "gonio_fit");
// pbrt-v4 scene-file lines: MakeNamedMaterial `name` (and helpers `name`_diffuse, `name`_lobe
// for a mix), then NamedMaterial `name`.
Result<MaterialExport> export_pbrt(const Model& model, std::span<const double> params,
                                   const std::string& name = "gonio_fit");

// The largest relative excess of the height-correlated Smith G (pbrt-v4) over the separable
// G1·G1 (gonio, Mitsuba) for GGX with roughness alpha, over θ_i, θ_o ≤ theta_max_deg:
// Λ_iΛ_o / (1 + Λ_i + Λ_o) at θ_i = θ_o = theta_max_deg, Λ(θ) = (√(1 + α² tan²θ) − 1)/2
// (Walter et al. 2007, eq. 34 in Λ form; Heitz 2014, eq. 72).
double ggx_correlated_g_excess(double alpha, double theta_max_deg);
// The largest |F_conductor(1, k(f0); c) − F_Schlick(f0; c)| over c = cos θ_d in [0, 1], with
// k = 2√f0/√(1−f0), and the θ_d (degrees) where it occurs.
struct FresnelDeviation {
  double max_abs = 0;
  double at_theta_d_deg = 0;
};
FresnelDeviation schlick_as_conductor_deviation(double f0);

}  // namespace gonio::brdf
