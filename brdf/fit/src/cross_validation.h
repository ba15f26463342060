// The held-out side of model selection (model_selection.h): folds made of whole cells of
// incident direction, and a model's k-fold cross-validation on them.
#pragma once

#include <cstddef>
#include <vector>

#include "gonio/brdf/fitter.h"
#include "gonio/brdf/model.h"
#include "gonio/brdf/model_selection.h"

namespace gonio::brdf::internal {

// The samples of `d` at `indices`, in that order.
FitData take(const FitData& d, const std::vector<std::size_t>& indices);

// A fixed pseudo-random subset of at most `m` sample indices (all when m is 0 or more than
// the data), in their original order.
std::vector<std::size_t> subset_indices(std::size_t n, std::size_t m, std::uint64_t seed);

// The fold of each sample: the incident direction's cell on a grid of `cell_deg` over the
// projected hemisphere (sin θ cos φ, sin θ sin φ), the cells dealt to the folds by a hash.
// With fewer than two cells per fold (data of a few incident directions), the samples are
// dealt one by one instead, so that every fold has samples.
std::vector<int> direction_folds(const FitData& d, int folds, double cell_deg);

// k-fold cross-validation: each fold's complement fitted from `start` (model parameters),
// that fold's held-out r² per sample (robust loss included when `options` has one); the
// error names the fold whose fit failed.
Result<CrossValidation> cross_validate(const Model& model, const std::vector<double>& start,
                                       const FitData& d, const std::vector<int>& fold_of, int folds,
                                       const FitOptions& options, int* fits);

// Held-out losses below this are rounding: two models that both fit exact data are not told
// apart by it (the BIC's floor of (1e-6)² on the mean squared residual, fitter.h).
inline constexpr double kLossFloor = 1e-12;

// The paired comparison of two models' held-out losses on the same samples, each floored at
// kLossFloor: the mean of a − b and its standard error.
struct PairedDifference {
  double mean = 0, se = 0;
};
PairedDifference paired_difference(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace gonio::brdf::internal
