// The data's common scale error, for the fit's systematic standard errors (fitter.h,
// FitSummary::stderrs_systematic). FitData::sigma_sys gives each value's systematic σ, which
// gonio's pipeline computes as f_r · u with u the radiometric scale's relative uncertainty
// (the instrument constant's standard error and the white standard's certificate): one
// error s ~ N(0, 1) that moves every value y_i to y_i + s·sigma_sys_i together, its σ in
// proportion.
#pragma once

#include <vector>

#include "gonio/brdf/fit_data.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/model.h"

namespace gonio::brdf::internal {

// Whether the data give a systematic σ above 0 for any sample.
bool has_scale_error(const FitData& d);

// The median of sigma_sys / f over the samples with f > 0 (0 when none): the relative scale
// uncertainty, for the reports.
double median_relative_scale(const FitData& d);

// ∂r_i/∂s at `params`: each sample's residual (with the robust loss, as the fit's cost has
// it) as the data move by s·sigma_sys, by a central difference.
std::vector<double> scale_slopes(const Model& model, const std::vector<double>& params,
                                 const FitData& d, const FitOptions& o, int threads);

}  // namespace gonio::brdf::internal
