// The pixel pipeline: one linear image (linear_image.h), its pose and the calibration in;
// BRDF samples out, one per patch of the sample (docs/pipeline.md, "Patches").
//
// Per pixel, with its geometry from pixel_geometry.h and the instrument constant C of the
// white reference (white_reference.h):
//   f_r = rate / (C · V · cos θ_i / r_L²),
//   var(f_r) = var(rate) / (C V cos θ_i / r_L²)² + (f_r · prnu_rms)²
// A patch is a bin of bin_px × bin_px sensor pixels of the image's ROI (tiled from the ROI's
// corner; the last row and column of bins may be smaller). Its value is the plain mean of
// its usable pixels' f_r (unweighted: weights from signal-dependent variances would bias
// it), σ = sqrt(Σ var(f_r))/n the statistical standard deviation of that mean, each then
// corrected for the curvature of f_r across the patch, estimated from the neighbouring
// patches (patch_curvature.h: the mean is f_r at the patch's mean pixel position plus
// ½ tr(H S), a bias that widens glossy lobes), and
// sigma_systematic = f_r sqrt((σ_C / C)² + u_cert²) the part common to every sample of the
// run (the instrument constant's standard error and the white standard's certified
// uncertainty, PipelineCalibration), kept apart so that a fit can treat it as the
// correlated scale error it is. The image position is the mean of the used pixels'; the
// directions (θ, φ in degrees, docs/reference.md §2.2) and the point are those of the ray
// through that position, where the corrected value belongs.
//
// A pixel is usable when its ray meets the sample plane inside the sample less the edge
// margin, the lamp is in front (cos θ_i > 0), θ_i and θ_o are within the grazing limit and
// the linear image's flags are clear (saturated and defect pixels are left out; pixels
// below the noise floor are kept, their rate is still an unbiased estimate). A patch's flags
// say which exclusions happened among its pixels; see PatchFlag for what the fitter does.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gonio/brdf/measured_sample.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/calibration/linear_image.h"
#include "gonio/calibration/pixel_geometry.h"
#include "gonio/common/error.h"

namespace gonio::calibration {

// Patch flags (bits). A fitter fits the samples with (flags & kPatchRejectMask) == 0: the
// others are kept in the file for the record and for diagnosis.
enum PatchFlag : std::uint16_t {
  kPatchSaturated = 1 << 0,     // a pixel was saturated: the value is biased low (reject)
  kPatchShadowed = 1 << 1,      // a pixel had the lamp behind the sample (reject)
  kPatchOffSample = 1 << 2,     // a pixel was off the sample or in its margin (kept: the
                                // value is from the pixels on it)
  kPatchGrazing = 1 << 3,       // a pixel was beyond the grazing limit (reject)
  kPatchTooFewPixels = 1 << 4,  // fewer usable pixels than min_pixels (reject)
  kPatchDefect = 1 << 5,        // a pixel was a defect and left out (kept)
  kPatchNoSignal = 1 << 6,      // a pixel was below the noise floor, kept in the mean (kept)
  kPatchRelative = 1 << 7,      // uncalibrated: brdf in relative units, no absolute scale
                                // (reject for an absolute fit, keep for a relative one)
  kPatchNegative = 1 << 8,      // the mean f_r was negative (noise); the file says 0 (reject)
  kPatchUncorrected = 1 << 9,   // the value is the plain mean: its curvature correction could
                                // not be estimated or was too large (kept)
};
inline constexpr std::uint16_t kPatchRejectMask = kPatchSaturated | kPatchShadowed | kPatchGrazing |
                                                  kPatchTooFewPixels | kPatchRelative |
                                                  kPatchNegative;

// "saturated|grazing" for messages and the docs.
std::string describe_patch_flags(std::uint16_t flags);

struct PipelineOptions {
  int bin_px = 16;                    // side of a patch in sensor pixels
  double grazing_limit_deg = 85;      // θ_i and θ_o beyond this are not used
  double sample_size_mm = 50;         // side of the square sample
  double edge_margin_mm = 2;          // stay this far inside the sample's border
  int min_pixels = 64;                // a patch needs this many usable pixels
  bool keep_off_sample_bins = false;  // also return bins with no pixel on the sample

  // Every option in its domain; the message names it, its value and the bound.
  Result<void> validate() const;
};

// What the pipeline needs of a calibration (calibration_set.h makes it from a stored one).
struct PipelineCalibration {
  InstrumentGeometry geometry;
  FlatField flat_field;
  double instrument_constant = 1;        // C of white_reference.h
  double instrument_constant_sigma = 0;  // its standard error (the measurement's)
  // The white standard's certificate's relative standard uncertainty (WhiteCertificate::
  // relative_sigma): a scale error of C that the measurement cannot see. The systematic σ
  // is f_r · sqrt((σ_C / C)² + certificate_relative_sigma²).
  double certificate_relative_sigma = 0;
  // The sensor's PRNU (sensor_calibration.h): each pixel's gain differs from the flat field's
  // by this relative rms, a fixed pattern that a patch's mean averages like noise, so it
  // adds (f_r · prnu_rms)² to each pixel's variance.
  double prnu_rms = 0;
  bool relative = false;  // no absolute scale: every patch says kPatchRelative
  std::string id;         // the calibration's id, for the run's record

  Result<void> validate() const;
};

// A measured sample (brdf/measured_sample.h: relative units with kPatchRelative) and the
// bin of the ROI's tiling it came from. The store keeps the MeasuredSample part.
struct PatchSample : brdf::MeasuredSample {
  int bin_col = 0, bin_row = 0;  // the bin's place in the ROI's tiling
};

// Keeps the ray table of the last ROI, so that a run of frames with one ROI pays for the
// undistortion once. Not for use from several threads at once.
class Pipeline {
 public:
  static Result<Pipeline> create(const PipelineCalibration& calibration,
                                 const PipelineOptions& options = {});

  const PipelineOptions& options() const { return options_; }
  const PipelineCalibration& calibration() const { return calibration_; }

  // Errors name the image's inconsistent array or a ROI off the calibrated sensor.
  Result<std::vector<PatchSample>> process(const LinearImage& image, const Joints& joints);
  // One byte per pixel of `roi`, 1 where process() would use the pixel by geometry alone
  // (on the sample inside the margin, lit, within the grazing limit): the pixels that matter
  // to the bracket planner (hdr.h) at this pose.
  Result<std::vector<std::uint8_t>> sample_mask(const Roi& roi, const Joints& joints);

 private:
  Pipeline(const PipelineCalibration& c, const PipelineOptions& o) : calibration_(c), options_(o) {}
  Result<void> ensure_table(const Roi& roi);

  PipelineCalibration calibration_;
  PipelineOptions options_;
  std::optional<RayTable> table_;
  PixelRows rows_;
};

// One frame without keeping a Pipeline.
Result<std::vector<PatchSample>> process(const LinearImage& image, const Joints& joints,
                                         const PipelineCalibration& calibration,
                                         const PipelineOptions& options = {});

// The patches as sample-file rows (docs/reference.md §5.2): theta_i, phi_i, theta_o, phi_o, brdf,
// sigma, plus the columns sigma_sys, pixels, flags, x_mm, y_mm, u_px, v_px. Flagged patches
// are kept with their flags; a negative mean is written as 0 with kPatchNegative. Two kinds
// cannot be sample-file rows and are left out, counted in *left_out when given: patches
// without a single usable pixel (no value, no σ > 0) and patches whose mean direction lies
// below the horizon (a shadowed patch's θ_i > 90°). The PatchSamples keep them for the store.
struct SampleFileLeftOut {
  std::size_t no_pixels = 0;
  std::size_t beyond_horizon = 0;
};
brdf::SampleSet to_sample_set(std::span<const PatchSample> patches, std::string origin,
                              SampleFileLeftOut* left_out = nullptr);

}  // namespace gonio::calibration
