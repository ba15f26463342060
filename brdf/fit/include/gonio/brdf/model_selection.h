// `--model auto`: find the simplest model family that the data support, judged on held-out
// data.
//
// 1. Screening, on a fixed random subset of the samples (SelectionOptions::screen_samples):
//    the diffuse term alone, then the diffuse term plus each lobe of `first_lobes` (every
//    microfacet distribution with each Fresnel term, and the empirical lobes), and the models
//    with a diffuse term of their own (Ashikhmin-Shirley). The `beam` best of these by the
//    Bayesian information criterion (Schwarz 1978), BIC = n ln(RSS/n) + k ln n in the fit's
//    residual space, grow when they beat the diffuse term alone by more than `bic_margin` (10
//    is "very strong" on the scale of Kass and Raftery 1995) and gain nearly as much as the
//    best (`beam_window`): the lobe made anisotropic, and a
//    second lobe (the same one, and the same distribution without its Fresnel term: a clear
//    coat over a rough base). The best grown model then has its first microfacet lobe's
//    Fresnel term chosen again: a Fresnel term cannot be judged while the lobe's shape is
//    wrong (an isotropic lobe on brushed metal).
// 2. Outliers: the residuals of the best model so far are compared with their bulk
//    (1.4826 × the median absolute deviation, a normal's σ). When more than `tail_fraction` of
//    them lie beyond `tail_scales` bulk scales (a normal puts 6·10⁻⁷ there), the screening is
//    repeated with a Cauchy loss of scale `cauchy_scales` bulk scales (the bulk of a robust
//    refit's residuals: a plain fit's follow the outliers), and every later fit is robust;
//    Outliers says so and which samples the final fit down-weighted.
// 3. Cross-validation of the `finalists` best by BIC, with the models each grew from: k-fold
//    on a subset of `cv_samples`, the folds made of whole cells of incident direction
//    (`fold_cell_deg` wide), so that each fold's error is measured at incident directions the
//    fit did not see. A model that extrapolates badly has a held-out error far above its
//    in-sample error, and loses. The chosen model is the one of lowest held-out loss, or,
//    among the models whose held-out loss is within `equivalence_se` paired standard errors
//    of it (the data cannot tell them apart), the one with the fewest parameters. BIC's choice
//    is reported beside it as a second opinion, with the runner-up.
// 4. The chosen model is fitted on all the samples from its screening optimum.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "gonio/brdf/fitter.h"

namespace gonio::brdf {

// The first step's lobes: each microfacet distribution with each Fresnel term, and the
// empirical lobes.
std::vector<std::string> default_first_lobes();

struct SelectionOptions {
  FitOptions fit;
  double bic_margin = 10.0;
  std::vector<std::string> first_lobes = default_first_lobes();
  // Models with a diffuse term of their own, screened beside "lambert+<lobe>".
  std::vector<std::string> first_models = {"ashikhmin_shirley"};
  std::size_t screen_samples = 3000;  // 0: all
  int beam = 2;
  double beam_window = 0.05;  // a beam member gains at least 1 − this of the best one's ΔBIC
  int finalists = 3;
  int folds = 5;
  std::size_t cv_samples = 8000;  // 0: all
  double fold_cell_deg = 10.0;
  double equivalence_se = 2.0;
  // Outlier detection (step 2); false: the fit's own FitOptions::robust throughout.
  bool detect_outliers = true;
  double tail_scales = 5.0;
  double tail_fraction = 0.005;
  double cauchy_scales = 3.0;

  Result<void> validate() const;
};

// Held-out and in-sample errors of one model, in the fit's residual space (the robust loss
// applied when the fits are robust): the mean of r² per sample.
struct CrossValidation {
  double heldout = 0;           // mean held-out r², over every sample of the cross-validation set
  double heldout_se = 0;        // its standard error
  double insample = 0;          // mean in-sample r², over the folds' training sets
  double heldout_log_rmse = 0;  // RMS of log(ε + m) − log(ε + f) held out
  std::vector<double> losses;   // each sample's held-out r², in the set's order
};

struct Candidate {
  std::string model;
  int level = 0;       // 0 the diffuse term, 1 one lobe, 2 grown
  std::string parent;  // the model it grew from ("" for levels 0 and 1)
  int num_parameters = 0;
  FitSummary summary;  // on the screening subset
  std::optional<CrossValidation> cv;
};

// What the outlier detection found and, when the fit is robust, whom it down-weighted.
struct Outliers {
  bool robust = false;    // the chosen fit used a robust loss
  bool detected = false;  // ... because step 2 found heavy tails
  std::string reason;
  double bulk_scale = 0;     // of the first-step residuals (1.4826 MAD)
  double tail_fraction = 0;  // beyond tail_scales bulk scales
  // Samples of the final fit whose robust weight ρ'(r²) is below ½, by index in the data.
  std::vector<std::size_t> down_weighted;
  std::vector<double> weights;  // theirs
};

struct Selection {
  std::string chosen;
  FitSummary fit;  // of the chosen model, on all the samples
  std::vector<Candidate> candidates;
  std::string runner_up;   // the next best by held-out loss ("" when only one finalist)
  std::string bic_choice;  // the lowest screening BIC
  std::size_t screened_on = 0, cross_validated_on = 0;
  int folds = 0;
  int fits = 0;  // fits run, the cross-validation folds and the final fit included
  double time_s = 0;
  Outliers outliers;
  std::string reason;  // one line per decision

  const Candidate* candidate(const std::string& model) const;
};

Result<Selection> select_model(const FitData& data, const SelectionOptions& options);

}  // namespace gonio::brdf
