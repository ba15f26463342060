// HDR capture: how to bracket exposures of one target (BracketPlanner) and how to merge the
// bracket into the LinearImage the pixel pipeline takes in (merge_hdr).
//
// Merge (docs/radiometry.md, "Merge"). For pixel i and lit exposure k of time t_k with the
// monitor reading m_k, the raw value y_k gives the estimate
//   x_k = (y_k − dark_k) / (t_k m_k)                       DN / (s · A)
// with dark_k the dark model's dark(t_k) (or the mean of the dark frames at t_k when
// MergeOptions::use_dark_frames). Its variance is evaluated at the MERGED estimate r̂, not
// at y_k (a frame's own noisy value would weight down its upward fluctuations and bias dim
// pixels low):
//   σ²_k = [ σ²(r̂ t_k m_k, t_k) + σ²_dark,k ] / (t_k m_k)²
// with σ²(μ, t) = SensorCalibration::variance_dn2 (μ/K + σ_read² + q²/12 + v_D t) and
// σ²_dark,k the dark estimate's own variance. The merged rate is the inverse-variance
// weighted mean r̂ = Σ x_k/σ²_k / Σ 1/σ²_k with variance 1/Σ 1/σ²_k, iterated (the first r̂
// comes from the longest unsaturated exposure). Exposure k is used for the pixel when
//   - y_k is below the calibration's saturation level, and
//   - the predicted value dark_k + r̂ t_k m_k + n σ is below it too (n =
//     saturation_margin_sigma): deciding on the prediction rather than on y_k alone keeps
//     an exposure from being dropped exactly when its noise is high, which would bias the
//     near-saturated pixels low;
//   - the predicted signal r̂ t_k m_k reaches noise_floor_sigma dark σ (exposures below the
//     floor carry almost no weight; they are used only if no exposure reaches it, and the
//     pixel is then flagged kPixelNoSignal).
// A value at or above saturation in one exposure makes every exposure with more light
// (t · m) unusable for that pixel too. A pixel with no usable exposure, or whose least-lit
// exposure is itself within the margin of saturation at the estimate, is flagged
// kPixelSaturated, with the least-lit exposure's estimate as a lower bound and used = 0. The dark
// model's uncertainty is treated as independent between exposures (it is common to them; at the
// calibration's frame counts it is below 1e-3 of the read noise variance, see docs/radiometry.md).
//
// Planner. The first exposure is a pilot at start_exposure_s. While more than
// max_saturated_fraction of the pixels that matter are saturated in every exposure taken,
// the next is shorter by step_factor (down to min_exposure_s). Then, from the merge of the
// frames so far, the dim pixels are those at the dim_percentile-th percentile of SNR among
// the pixels that matter with a rate of at least dim_floor_relative times the peak; while
// their SNR is below target_snr the next exposure is the one that would bring them to the
// target (from the noise model), but at most step_factor times the longest so far, within
// min … max_exposure_s and the remaining total exposure time. The planner stops when the
// total or the count limit leaves no exposure that would raise the dim SNR by 2 %.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>

#include "gonio/calibration/bracket_options.h"
#include "gonio/calibration/exposure.h"
#include "gonio/calibration/linear_image.h"
#include "gonio/calibration/sensor_calibration.h"
#include "gonio/common/error.h"

namespace gonio::calibration {

struct MergeOptions {
  double saturation_margin_sigma = 3;  // predicted value + this many σ below saturation
  double noise_floor_sigma = 3;        // signal below this many dark σ: "below the floor"
  int iterations = 3;                  // re-evaluations of the variances at the estimate
  bool use_dark_frames = false;        // dark frames at a lit exposure's time replace the model
  int threads = 1;                     // rows split over threads; the result does not change

  Result<void> validate() const;
};

// Merges the lit exposures of `exposures` (dark ones are the dark frames of
// use_dark_frames, otherwise ignored). All must share ROI, pixel format, gain and black
// level, and match the calibration's format, gain and black level; errors name the
// exposure index and the field. At most 32 lit exposures, each with its light t · monitor
// within 10⁻³⁰ … 10³⁰ s·A (far beyond any instrument; the merge's weights stay finite).
Result<LinearImage> merge_hdr(std::span<const Exposure> exposures, const SensorCalibration& cal,
                              const MergeOptions& options = {});

enum class BracketState {
  kExpose,    // take exposure_s next
  kComplete,  // the dim pixels reach the target SNR
  kStopped,   // a limit was reached first; the reason says which
};

struct BracketStep {
  BracketState state = BracketState::kExpose;
  double exposure_s = 0;          // the next exposure (kExpose)
  std::string reason;             // one line for the run log
  double dim_snr = 0;             // the dim pixels' SNR in the frames so far (0 before any)
  double saturated_fraction = 0;  // of the pixels that matter, saturated in every exposure
  double total_exposure_s = 0;    // of the lit exposures so far
};

class BracketPlanner {
 public:
  // Validates both option sets (errors name the field, the value and the bound).
  static Result<BracketPlanner> create(SensorCalibration calibration, BracketOptions options,
                                       MergeOptions merge = {});

  // What to do after the lit exposures `taken` (dark ones are passed to the merge). `mask`
  // is empty (every pixel matters) or one byte per pixel of the frames' ROI, nonzero where
  // the pixel matters (the sample's pixels). Deterministic.
  Result<BracketStep> next(std::span<const Exposure> taken,
                           std::span<const std::uint8_t> mask = {}) const;

  const BracketOptions& options() const { return options_; }
  const SensorCalibration& calibration() const { return calibration_; }

 private:
  BracketPlanner(SensorCalibration c, BracketOptions o, MergeOptions m)
      : calibration_(std::move(c)), options_(o), merge_(m) {}

  SensorCalibration calibration_;
  BracketOptions options_;
  MergeOptions merge_;
};

}  // namespace gonio::calibration
