// The fitter's residual of one sample (fitter.h gives the losses and their citations), as a
// template over the scalar: double, or a ceres::Jet for the automatic derivatives. The
// hand-written Jacobians (fitter_analytic.h) use the same functions for the values, so the
// two paths compute the same cost.
//
//   kLog       r = w (log(ε + m) − log(ε + f))
//   kRelative  r = w (m − f) / (ε + f)
//   kCosineL2  r = w (m − f) cos θ_i
//
// then the robust loss per sample, r ← sign(r)·sqrt(ρ(r²)).
#pragma once

#include <cmath>
#include <vector>

#include "fitter_parallel.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/jet.h"

namespace gonio::brdf::internal {

// The per-sample constants of a residual.
struct SampleTerms {
  double f;      // measurement
  double scale;  // multiplies the raw residual: sqrt(weight) / σ-of-the-space
  double cos_i;  // for kCosineL2
  double log_f;  // log(ε + f), for kLog
};
using SampleTermsVector = UninitializedVector<SampleTerms>;

template <typename T>
T robustify(const T& r, RobustLoss robust, double delta) {
  using std::abs;
  using std::log;
  using std::sqrt;
  switch (robust) {
    case RobustLoss::kNone:
      return r;
    case RobustLoss::kHuber: {
      // ρ(s) = s for s ≤ δ², 2δ√s − δ² beyond: r' = sign(r) sqrt(2δ|r| − δ²).
      if (abs(value_of(r)) <= delta) return r;
      const T mag = sqrt(2.0 * delta * abs(r) - delta * delta);
      return value_of(r) >= 0 ? mag : -mag;
    }
    case RobustLoss::kCauchy: {
      // ρ(s) = δ² log(1 + s/δ²): r' = r sqrt(log1p(x)/x), x = r²/δ², with the series near 0
      // so that the derivative at r = 0 is finite.
      const T x = r * r / (delta * delta);
      if (value_of(x) < 1e-6) return r * (1.0 - x / 4.0);
      return r * sqrt(log(1.0 + x) / x);
    }
  }
  return r;
}

// The residual before the robust loss.
template <typename T>
T raw_residual(const T& m, const SampleTerms& s, const FitOptions& o) {
  using std::log;
  switch (o.loss) {
    case FitLoss::kLog:
      return (log(o.epsilon + m) - s.log_f) * s.scale;
    case FitLoss::kRelative:
      return (m - s.f) * (s.scale / (o.epsilon + s.f));
    case FitLoss::kCosineL2:
      return (m - s.f) * (s.scale * s.cos_i);
  }
  return T(0.0);
}

template <typename T>
T residual(const T& m, const SampleTerms& s, const FitOptions& o) {
  return robustify(raw_residual(m, s, o), o.robust, o.robust_scale);
}

// The residual and its derivative with respect to the model value m, for the hand-written
// Jacobians: dr/dm = ρ'·(∂r_raw/∂m), with ∂r_raw/∂m = w/(ε + m), w/(ε + f), w cos θ_i.
inline double residual_and_slope(double m, const SampleTerms& s, const FitOptions& o,
                                 double* dr_dm) {
  double r = 0, slope = 0;
  switch (o.loss) {
    case FitLoss::kLog:
      r = (std::log(o.epsilon + m) - s.log_f) * s.scale;
      slope = s.scale / (o.epsilon + m);
      break;
    case FitLoss::kRelative:
      slope = s.scale / (o.epsilon + s.f);
      r = (m - s.f) * slope;
      break;
    case FitLoss::kCosineL2:
      slope = s.scale * s.cos_i;
      r = (m - s.f) * slope;
      break;
  }
  if (o.robust == RobustLoss::kNone) {
    *dr_dm = slope;
    return r;
  }
  // The robust loss's derivative through a one-component Jet of the same template.
  using Jet1 = ceres::Jet<double, 1>;
  const Jet1 rr = robustify(Jet1(r, 0), o.robust, o.robust_scale);
  *dr_dm = rr.v[0] * slope;
  return rr.a;
}

// One sample's terms from its value, σ, cos θ_i and weight: its scale is sqrt(weight),
// divided by σ in the loss's space when use_sigma.
SampleTerms sample_term(double f, double sigma, double cos_i, double weight, bool use_sigma,
                        const FitOptions& o);
// Every sample's terms, σ used when o.use_sigma and the data have it.
SampleTermsVector sample_terms(const FitData& d, const FitOptions& o, int threads);

}  // namespace gonio::brdf::internal
