// Fitting a Model to measured BRDF samples with Ceres: Options in, Summary out.
//
//   FitData data = *make_fit_data(samples);         // directions, values, σ, weights
//   FitSummary s = *fit(*make_model("lambert+ggx"), data, FitOptions{});
//   std::cout << s.brief_report();
//
// Residuals, one per sample, evaluated over blocks of FitOptions::block_size samples (one
// Ceres residual block each, so Ceres's per-block overhead is paid once per block), with
// automatic derivatives (one pass of the models' Jet evaluation per block for models of
// up to kJetStride parameters, ceres::DynamicAutoDiffCostFunction beyond) and Ceres's
// threads over the blocks. Sums of Lambert and Blinn-Phong components, and sums of Lambert
// and microfacet lobes (GGX or Beckmann, isotropic or anisotropic, each with F = 1,
// Schlick's, the exact dielectric or the exact conductor Fresnel term: lambert+ggx_schlick,
// lambert+beckmann_conductor, lambert+ggx_schlick+ggx, lambert+ggx_aniso, ...) or Ward lobes
// (ward, ward_aniso) have hand-written derivatives instead (brdf/fit/src/fitter_analytic.h,
// fitter_microfacet.h, fitter_microfacet_aniso.h and fitter_ward.h, checked against the Jets
// and by ceres::GradientChecker in tests/brdf/fit/fitter_analytic_test.cc), with what depends
// on the directions computed once a fit; a model mixing Blinn-Phong with microfacet or Ward
// lobes, a model of more than 10 parameters and the other models keep the Jets. On the
// hand-written path the refinement of a subsampled fit's winner on all the samples runs as
// gonio's own Levenberg-Marquardt on the P × P normal equations, accumulated block by block
// in parallel (brdf/fit/src/fitter_normal_lm.h, Ceres's trust-region rules).
// FitSummary::solver says which ran. The losses:
//   kLog       r = w (log(ε + m) − log(ε + f))          Löw et al. 2012; ALTA's log option
//   kRelative  r = w (m − f) / (ε + f)
//   kCosineL2  r = w (m − f) cos θ_i                     Ngan, Durand, Matusik 2005
// where m is the model, f the measurement and w = sqrt(weight); with σ given and
// use_sigma, each residual is divided by the σ of its own space (σ/(ε+f) for kLog and
// kRelative, σ cos θ_i for kCosineL2), so that the cost is a χ²/2. A robust loss (Huber,
// Cauchy) applies per sample, not per block: r ← sign(r)·sqrt(ρ(r²)).
//
// The fit runs in unconstrained variables (ParameterSpec::transform: log for roughnesses and
// exponents, logistic for bounded parameters; scales keep their lower bound as a Ceres
// bound, so that a true zero is reachable). Starts: a spread of the nonlinear parameters
// (log-spaced widths, spread bounded parameters) with the linear scales of every start
// solved from the data by non-negative least squares; the best `refine` of `starts` are
// refined with Ceres, and a report says when refined starts end at different BRDFs of
// similar cost (multimodality). On large data (more than start_subsample samples) the
// starts are scored and refined on a fixed random subset and only the winner is refined on
// all the samples: the multi-start search costs what it costs on the subset, and the result
// is the optimum on all the data. Standard errors: the covariance (JᵀJ)⁻¹ in the form
// ceres::Covariance's DENSE_SVD gives it, from the SVD of the P × P factor R of J = QR,
// accumulated block by block (J itself is never held); when the Jacobian is rank-deficient
// (a singular value below 1e-7 of the largest, Ceres's rule) the summary says so, with the
// model's own account of what is not identifiable, instead of giving numbers. When the
// samples carry a systematic σ (FitData::sigma_sys: gonio's pipeline gives the radiometric
// scale's, common to every sample of a run), the summary also gives each parameter's
// systematic standard error, the shift of the linearised solution under one standard
// deviation of that common scale error, Δu = −(JᵀJ)⁻¹ Jᵀ ∂r/∂s (Jᵀ ∂r/∂s from the same
// Jacobian pass as the covariance, ∂r/∂s by a central difference of the residuals), and the
// total sqrt(statistical² + systematic²). The samples' statistical σ stays independent
// per sample; the systematic part enters once, fully correlated, instead of being added to
// each sample's σ (which would count it as if it averaged out).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gonio/brdf/degeneracy.h"
#include "gonio/brdf/fit_data.h"
#include "gonio/brdf/model.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/brdf/shading_frame.h"
#include "gonio/common/error.h"

namespace gonio::brdf {

enum class FitLoss { kLog, kRelative, kCosineL2 };
enum class RobustLoss { kNone, kHuber, kCauchy };
// Ceres's linear solver for the Gauss-Newton steps: QR of the Jacobian, or Cholesky of
// JᵀJ (no copy of the n × P Jacobian, squares its condition number). kAuto: QR for the
// multi-start search, Cholesky for the refinement of the winner on all the samples of a
// subsampled fit, which starts next to the optimum, where the condition number only changes
// the steps, not the point they converge to.
enum class FitLinearSolver { kAuto, kDenseQr, kDenseNormalCholesky };
std::string_view to_string(FitLoss loss);
std::string_view to_string(RobustLoss loss);
Result<FitLoss> parse_fit_loss(std::string_view name);        // "log", "relative", "cosine"
Result<RobustLoss> parse_robust_loss(std::string_view name);  // "none", "huber", "cauchy"

struct FitOptions {
  FitLoss loss = FitLoss::kLog;
  double epsilon = 1e-3;  // sr⁻¹: ε of the log and relative losses
  RobustLoss robust = RobustLoss::kNone;
  double robust_scale = 0.1;  // δ, in residual units
  bool use_sigma = true;
  int starts = 12;  // starting points generated
  int refine = 3;   // of which the best are refined
  // With more samples than this, the starts are scored and refined on a fixed pseudo-random
  // subset of this many samples, and only the winner is refined again on all of them (the
  // multi-start search needs the shape of the data, not all of it); 0: always all samples.
  int start_subsample = 5000;
  int max_iterations = 200;
  int threads = 0;  // 0: every core
  int block_size = 1024;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  bool compute_covariance = true;
  FitLinearSolver linear_solver = FitLinearSolver::kAuto;
  // Hand-written Jacobians where the fitter has them (sums of Lambert and Blinn-Phong
  // components; brdf/src/fitter_analytic.h), the Jets of the model's template otherwise.
  // false: the Jets for every model (the reference).
  bool analytic_derivatives = true;
  // With a hand-written Jacobian, the unbounded Cholesky refinement of a subsampled fit's
  // winner on all the samples runs as gonio's own Levenberg-Marquardt on the P × P normal
  // equations, accumulated block by block in parallel (Ceres 2.1's trust-region rules,
  // brdf/src/fitter_normal_lm.h) instead of Ceres on the n × P Jacobian. false: Ceres.
  bool normal_equations_refinement = true;
  // Optional starting point in model parameters (all of them); replaces the generated
  // starts when not empty.
  std::vector<double> initial;

  // The first option out of range, by name, value and bound.
  Result<void> validate() const;
};

struct FitMetrics {
  std::size_t n = 0;
  double rmse = 0;         // sr⁻¹
  double log_rmse = 0;     // of log(ε + f)
  double max_rel_err = 0;  // max |m − f| / (ε + f)
  double bic = 0;          // n ln(max(2 cost / n, 1e-12)) + k ln n, in the fit's residual space
};

// One start. With FitOptions::start_subsample in effect, its costs and final parameters
// are those on the subset; the summary's are on all the data.
struct FitStart {
  std::vector<double> initial;  // model parameters
  std::vector<double> final;
  double initial_cost = 0;
  double final_cost = 0;
  bool refined = false;
};

struct FitSummary {
  std::string model;
  std::vector<std::string> names;
  std::vector<double> params;
  // Standard errors, valid when covariance_ok; otherwise covariance_message says why not.
  // These are the statistical ones, from the samples' σ (or the residuals' spread).
  std::vector<double> stderrs;
  bool covariance_ok = false;
  std::string covariance_message;
  // When the data carry a systematic σ (FitData::sigma_sys) and covariance_ok: what one
  // standard deviation of the data's common scale error moves each parameter by (the fit
  // linearised at the solution, as the covariance is), and the total standard error
  // sqrt(stderr² + systematic²). Empty otherwise. scale_sigma_rel: the median
  // sigma_sys / f of the data, the relative scale uncertainty that was propagated.
  std::vector<double> stderrs_systematic;
  std::vector<double> stderrs_total;
  double scale_sigma_rel = 0;
  std::vector<Degeneracy> degeneracies;  // at the solution, from the model
  FitMetrics metrics;
  std::string termination;  // Ceres's, e.g. "CONVERGENCE"
  bool usable = false;      // Ceres ended in CONVERGENCE or NO_CONVERGENCE with a finite cost
  std::string message;
  // Which solver and derivatives ran, e.g. "Ceres DENSE_QR, Jets" (on the subset, then on
  // all the samples when subsampled).
  std::string solver;
  int iterations = 0;       // of the winning start (on the subset, then on all the data)
  bool subsampled = false;  // the starts ran on a subset (FitOptions::start_subsample)
  double time_s = 0;        // the whole fit, all starts
  double initial_cost = 0;
  double final_cost = 0;
  std::vector<FitStart> starts;
  bool multimodal = false;
  std::string multimodality;  // what disagreed, when multimodal
  FitOptions options;

  std::string brief_report() const;
  std::string full_report() const;
};

Result<FitSummary> fit(const Model& model, const FitData& data, const FitOptions& options);

// The model at the given parameters over the data, in the same metrics as a fit.
FitMetrics evaluate_metrics(const Model& model, const std::vector<double>& params,
                            const FitData& data, const FitOptions& options);

// Each sample's residual at `params` in the fit's space (FitOptions::loss, σ and weights), with
// the robust loss applied (r ← sign(r)·sqrt(ρ(r²)), so that r² is the sample's share of the
// cost) when `robust`, without it otherwise.
std::vector<double> fit_residuals(const Model& model, const std::vector<double>& params,
                                  const FitData& data, const FitOptions& options, bool robust);

}  // namespace gonio::brdf
