// Hand-written derivatives for the common few-parameter models, in the fitter's
// unconstrained variables u (identity for the scales and angles, log for exponents and
// roughnesses, logistic for the bounded Fresnel parameters): sums of Lambert and Blinn-Phong
// components (lambert+blinn_phong, blinn_phong, ...), and sums of Lambert and microfacet
// lobes, GGX or Beckmann, isotropic or anisotropic, each with or without a Fresnel term
// (lambert+ggx, lambert+ggx_schlick, lambert+ggx_schlick+ggx, lambert+beckmann_conductor,
// lambert+ggx_aniso, ...; fitter_microfacet.h, fitter_microfacet_aniso.h), or Ward's lobe,
// isotropic or anisotropic (fitter_ward.h, on the microfacet lobes' terms), up to
// kMaxAnalyticParameters parameters. Every other model uses the Jets of its template
// (fitter.cc), among them a model with both Blinn-Phong and microfacet or Ward lobes: the
// two kinds keep different per-sample terms (DirectionTerms, MicrofacetTerms), and a sum of
// both is rare enough not to pay for a third. The Jets stay the reference: the values here
// are the same expressions in the same order as lambert.h and blinn_phong.h, so both paths
// give bit-identical model values (the isotropic microfacet lobes: the same formulas
// regrouped, within a few ulps; the anisotropic ones and Ward: the template's expressions,
// bit-identical), and tests/brdf/fit/fitter_analytic_test.cc checks the derivatives against
// the Jets and with ceres::GradientChecker.
//
// What depends on the directions only is computed once per data set: Blinn-Phong's
// cos^n θ_h = exp(n · ½ sin²θ_h · log(1 − sin²θ_h)/sin²θ_h) (blinn_phong.h) in DirectionTerms,
// so that a pass costs one exp per sample instead of the geometry, a log1p and a Jet exp;
// for the microfacet lobes the half vector's angles, each direction's cos θ and sin²θ and
// cos θ_d in MicrofacetTerms, so that a GGX pass costs two square roots and a few divisions
// per sample instead of the geometry in Jets (Beckmann: an exp, and an exp and an erfc per
// direction off its G1 = 1 branch; an anisotropic lobe also turns the directions into its
// frame).
//
//   Lambert       m = ρ/π                          ∂m/∂ρ = 1/π
//   Blinn-Phong   m = k_s (n + 8)/(8π) · L,  L = exp(n g),  g = ½ sin²θ_h · log1m(sin²θ_h)
//                 ∂m/∂k_s = (n + 8)/(8π) · L
//                 ∂m/∂n   = k_s/(8π) · L · (1 + (n + 8) g)
//   microfacet    m = ¼ k_s F(cos θ_d) D g_i g_o (cook_torrance.h): the formulas of D, G1,
//                 F and their derivatives, with their sources, in fitter_microfacet.h
//                 (isotropic) and fitter_microfacet_aniso.h (anisotropic)
//   Ward          m = k_s/(π α_x α_y) · (h·h)/h_z⁴ · exp(−e) (ward.h): in fitter_ward.h
// and ∂m/∂u = ∂m/∂p · dp/du through the parameter's transform (parameter.h); L is 0 with
// zero derivatives where n g < −700 (internal::exp_clamped), Beckmann's D and Ward's lobe
// likewise where their exponent is below −700, and the model is 0 with zero derivatives when a
// direction is on or below the horizon.
#pragma once

#include <ceres/cost_function.h>

#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include "fitter_microfacet.h"
#include "fitter_residual.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/model.h"

namespace gonio::brdf::internal {

// The per-sample terms that depend on the directions only.
struct DirectionTerms {
  double above;   // 1 when both directions are above the horizon, 0 otherwise
  double sin2_h;  // sin²θ_h of the half vector
  double log1m;   // log1m_over(sin²θ_h) = log(1 − sin²θ_h) / sin²θ_h
};

// A microfacet lobe's functions (fitter_analytic.cc), and those of Lambert plus that lobe.
struct LobeFunctions;

// The largest model the hand-written path takes (the size of its stack arrays).
inline constexpr int kMaxAnalyticParameters = 10;

class AnalyticModel {
 public:
  // The closed form of `model`, or nullopt when one of its components has none here.
  static std::optional<AnalyticModel> make(const Model& model);

  int num_parameters() const { return num_parameters_; }
  // Exactly lambert+blinn_phong, p = (ρ, k_s, n): the common case, evaluated by kernels with
  // the sizes known to the compiler.
  bool is_lambert_blinn_phong() const { return lambert_blinn_phong_; }
  // Exactly Lambert and one microfacet lobe, p = (ρ, k_s, α, Fresnel parameters), e.g.
  // lambert+ggx or lambert+beckmann_conductor: evaluated by kernels of that lobe.
  bool is_lambert_microfacet() const { return lambert_lobe_ != nullptr; }
  // Whether the model has microfacet lobes: then its per-sample terms are MicrofacetTerms (a
  // model has either Blinn-Phong or microfacet lobes here, never both).
  bool uses_microfacet() const { return microfacet_; }
  UninitializedVector<DirectionTerms> direction_terms(const FitData& d, int threads) const;
  UninitializedVector<MicrofacetTerms> microfacet_terms(const FitData& d, int threads) const;

  // The model's value at model parameters p.
  double value(const double* p, const DirectionTerms& t) const;
  // The value and ∂m/∂p (num_parameters() values).
  double value_and_gradient(const double* p, const DirectionTerms& t, double* dm_dp) const;
  // The same for a model with microfacet lobes.
  double value(const double* p, const MicrofacetTerms& t) const;
  double value_and_gradient(const double* p, const MicrofacetTerms& t, double* dm_dp) const;
  // Lambert and the one lobe's functions when is_lambert_microfacet(), else null.
  const LobeFunctions* lambert_lobe() const { return lambert_lobe_; }

 private:
  enum class Kind { kLambert, kBlinnPhong, kMicrofacet };
  struct Term {
    Kind kind;
    int offset;
    const LobeFunctions* lobe = nullptr;  // kMicrofacet
  };
  std::vector<Term> terms_;
  int num_parameters_ = 0;
  bool lambert_blinn_phong_ = false;
  bool microfacet_ = false;
  const LobeFunctions* lambert_lobe_ = nullptr;
};

// The residuals of a data set with the hand-written Jacobian in u.
class AnalyticResiduals {
 public:
  AnalyticResiduals(const Model& model, AnalyticModel analytic, const FitData& data,
                    const SampleTermsVector& terms, const FitOptions& options, int threads);

  std::size_t size() const { return terms_.size(); }
  int num_parameters() const { return analytic_.num_parameters(); }
  const AnalyticModel& analytic() const { return analytic_; }
  // The per-sample terms: directions() for Blinn-Phong lobes, microfacet() for microfacet
  // lobes (the other is empty).
  const UninitializedVector<DirectionTerms>& directions() const { return directions_; }
  const UninitializedVector<MicrofacetTerms>& microfacet() const { return microfacet_; }
  // The model's value at sample i, model parameters p.
  double value(const double* p, std::size_t i) const {
    return analytic_.uses_microfacet() ? analytic_.value(p, microfacet_[i])
                                       : analytic_.value(p, directions_[i]);
  }

  // Model parameters and dp/du from u.
  void parameters(const double* u, double* p, double* dp_du) const;
  // Residuals of samples [begin, end) at u; with jac, also their row-major Jacobian
  // (end − begin) × P.
  void evaluate(const double* u, std::size_t begin, std::size_t end, double* r, double* jac) const;
  // ½ Σ r² of samples [begin, end), and with jtj (P × P, column-major, full) and jtr (P)
  // also JᵀJ and Jᵀr, accumulated (added to what they hold).
  double normal_equations(const double* u, std::size_t begin, std::size_t end, double* jtj,
                          double* jtr) const;

 private:
  const Model& model_;
  AnalyticModel analytic_;
  const SampleTermsVector& terms_;
  const FitOptions& options_;
  UninitializedVector<DirectionTerms> directions_;
  UninitializedVector<MicrofacetTerms> microfacet_;
};

// A Ceres cost function of samples [begin, end) over the one parameter block u.
std::unique_ptr<ceres::CostFunction> make_analytic_block_cost(const AnalyticResiduals& residuals,
                                                              std::size_t begin, std::size_t end);

}  // namespace gonio::brdf::internal
