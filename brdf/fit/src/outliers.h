// Outliers for model selection (model_selection.h): whether residuals are far heavier-tailed
// than their bulk, and which samples a robust fit down-weighted.
#pragma once

#include <vector>

#include "gonio/brdf/fitter.h"

namespace gonio::brdf::internal {

struct TailCheck {
  double bulk_scale = 0;     // 1.4826 × the median absolute deviation from the median
  double tail_fraction = 0;  // of the residuals beyond `tail_scales` bulk scales
  bool heavy = false;        // tail_fraction > the limit
};

// The residuals' tails against their bulk: a normal puts 5.7·10⁻⁷ of its mass beyond five σ.
TailCheck check_tails(const std::vector<double>& residuals, double tail_scales,
                      double tail_fraction_limit);

// The weight ρ'(r²) that a robust loss of scale δ gives a raw residual r: 1 for the plain
// loss; Huber min(1, δ/|r|); Cauchy 1/(1 + r²/δ²).
double robust_weight(double r, RobustLoss robust, double delta);

}  // namespace gonio::brdf::internal
