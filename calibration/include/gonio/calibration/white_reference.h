// The absolute scale by the reference-ratio method (docs/pipeline.md, "The absolute scale"):
// a white reference standard of known BRDF, mounted in place of the sample and measured
// like a sample, fixes the instrument constant C of
//   rate(px) = C · V(px) · f_r,white(ω_i(px), ω_o(px)) · cos θ_i(px) / r_L(px)²
// (rate in DN/(s·A), linear_image.h; V the relative étendue cos⁴θ_c (1 + v2 ρ² + v4 ρ⁴) and
// the geometry per pixel, pixel_geometry.h). C lumps the lamp's intensity per monitor
// ampere, the lens's étendue and transmittance, the quantum efficiency and the conversion
// gain; it is the same for every pixel and pose, so the pipeline (pipeline.h) divides it out:
// f_r = rate / (C V cos θ_i / r_L²). The reference-ratio method of goniometric BRDF
// metrology (e.g. ASTM E1392, and the NIST STARR and PTB gonioreflectometers' practice of
// calibrating against a characterised diffuse standard).
//
// f_r,white is the standard's certified BRDF table when given (CertifiedTable), else its
// certified reflectance factor R(0°/45°) as a Lambertian f_r = R/π. Per interior pixel
// rate_k = C g_k with g_k = cos⁴θ_c f_r,white cos θ_i / r_L², fitted by least squares with
// weights from the geometry alone (the pixels' variances are estimated from their own
// values, and weighting by them would bias C low by ~1/N_e); the standard error comes from
// the pixels' variances (the sandwich estimator). The flat field is fitted from the same
// pixels when they determine it: rate_k = C g_k (1 + v2 ρ_k² + v4 ρ_k⁴), keeping
// the largest of {v2, v4}, {v2}, {} whose fitted factor at the radius where it is used
// (flat_field_rho) has a standard deviation within flat_field_tolerance; several white
// poses may be given, all pooled. Standard errors are scaled by sqrt(χ²/ν) when the scatter
// exceeds the pixels' variances (Birge ratio; the sensor's fixed pattern does that), never
// scaled down.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gonio/brdf/sample_file.h"
#include "gonio/calibration/linear_image.h"
#include "gonio/calibration/pixel_geometry.h"
#include "gonio/common/error.h"

namespace gonio::calibration {

// A certified BRDF table of an isotropic standard: f_r on a grid of θ_i × θ_o × Δφ
// (Δφ = |φ_o − φ_i| folded into [0°, 180°]), interpolated trilinearly; a dimension with one
// value is constant. Directions beyond the grid take the value at its edge (and are
// counted). Read from a sample file (docs/reference.md §5.1, brdf/sample_file.h) whose rows are the
// grid's nodes, in any order, each once.
class CertifiedTable {
 public:
  // Errors name the origin and the missing or repeated node.
  static Result<CertifiedTable> from_samples(const brdf::SampleSet& samples);
  static Result<CertifiedTable> read(const std::string& path);

  // f_r in sr⁻¹; *clamped (if given) says whether the direction was beyond the grid.
  double eval(const Vec3d& wi, const Vec3d& wo, bool* clamped = nullptr) const;
  const std::string& origin() const { return origin_; }
  std::size_t size() const { return values_.size(); }

 private:
  std::string origin_;
  std::vector<double> theta_i_, theta_o_, dphi_;  // ascending, degrees
  std::vector<double> values_;                    // [i][o][p]
};

// What the standard's calibration certificate states. Its uncertainty is a scale error common
// to every sample measured with the constant C it gives: C ∝ 1/f_r,white, so the relative
// standard uncertainty of R (or of the table) is C's, and the pipeline adds it to the
// samples' systematic σ (pipeline.h). It does not enter C's own standard error, which stays
// the measurement's (a white reference later in a run, against the same standard, compares
// with that). The defaults are no certificate: R = 0.99 of a nominal 99 % standard, with no
// uncertainty, serial or date stated.
struct WhiteCertificate {
  double reflectance_factor = 0.99;     // certified R(0°/45°)
  double reflectance_factor_sigma = 0;  // its standard uncertainty (k = 1); 0: not stated;
                                        // not with a table
  std::optional<CertifiedTable> table;  // used instead of R/π when present
  std::string table_file;               // where the table came from, for the record
  double table_relative_sigma = 0;      // the table's relative standard uncertainty (k = 1)
  std::string serial;                   // the standard's serial number; empty: not stated
  std::string certificate_date;         // the certificate's date, "YYYY-MM-DD"; empty: not stated

  // The message names the field, its value and the bound.
  Result<void> validate() const;
  double eval(const Vec3d& wi, const Vec3d& wo, bool* clamped = nullptr) const;
  // The relative standard uncertainty of f_r,white: of the table when there is one, else
  // σ_R / R.
  double relative_sigma() const;
  // The table's file (or origin) when there is a table; else empty.
  std::string table_name() const;
  // One line for logs and reports: "R(0°/45°) = 0.95 ± 0.0025 (k = 1), serial SRS-99-1234,
  // certificate of 2026-03-01", "certified table cert.csv (± 0.5 %, k = 1), …" or
  // "R(0°/45°) = 0.99, uncertainty not stated, serial not stated, …".
  std::string describe() const;
};

// The line of WhiteCertificate::describe() from its parts (table_file empty: no table); the
// calibration file's record says it the same way (CalibrationSet::White::describe).
std::string describe_certificate(double reflectance_factor, double reflectance_factor_sigma,
                                 std::string_view table_file, double table_relative_sigma,
                                 std::string_view serial, std::string_view certificate_date);

// "YYYY-MM-DD" with a real month and day (a certificate's date); the error says what is wrong.
Result<void> check_iso_date(std::string_view text);

// One exposure of the standard: its linear image and the pose it was taken at.
struct WhiteFrame {
  LinearImage image;
  Joints joints;
};

enum class FlatFieldModel { kCos4, kCos4V2, kCos4V2V4 };
std::string_view to_string(FlatFieldModel model);

struct WhiteReferenceOptions {
  double standard_size_m = 0.05;  // side of the square standard
  double edge_margin_m = 0.003;   // pixels this close to its border are not used
  bool fit_flat_field = true;     // false: cos⁴ alone
  // The flat field's factor must be known to this standard deviation at flat_field_rho
  // (tan of the chief ray's angle); a negative rho means the sensor's farthest corner.
  double flat_field_tolerance = 1e-3;
  double flat_field_rho = -1;
  std::size_t min_pixels = 100;

  // The message names the option, its value and the bound.
  Result<void> validate() const;
};

struct WhiteReference {
  double constant = 0;        // C, DN/(s·A) per (sr⁻¹ · m⁻²): on the optical axis
  double constant_sigma = 0;  // its standard error (statistical, Birge-scaled)
  double reduced_chi2 = 0;    // of the chosen fit
  std::size_t pixels = 0;     // interior pixels used, all frames
  std::size_t frames = 0;
  std::size_t table_clamped_pixels = 0;  // pixels beyond the certified table's grid
  FlatFieldModel flat_field_model = FlatFieldModel::kCos4;
  FlatField flat_field;
  double v2_sigma = 0, v4_sigma = 0;
  double flat_field_sigma = 0;                    // of the factor at the evaluation radius
  double rho_min = 0, rho_max = 0, rho_eval = 0;  // the data's span and the evaluation radius
  // Which flat field was chosen and why, in a sentence.
  std::string report;
};

// C, its standard error and the flat field from one or more frames of the standard. Errors
// name the frame and what is wrong (no interior pixels, a ROI that does not match the image).
Result<WhiteReference> measure_white_reference(std::span<const WhiteFrame> frames,
                                               const InstrumentGeometry& geometry,
                                               const WhiteCertificate& certificate,
                                               const WhiteReferenceOptions& options = {});

}  // namespace gonio::calibration
