// CalibrationSet: the stored calibration of one instrument, one JSON file
// (docs/pipeline.md, "The calibration file"): the camera's intrinsics and the gantry chain with
// their standard errors and RMS residuals, the sensor calibration (every Measured quantity
// with its standard error and frames, the dark model, PRNU; the photon-transfer points are
// not stored), the white reference's instrument constant with its certificate and geometry,
// and the flat field. A dark offset map (DarkModel::offset_map, only when the sensor shows a
// dark-signal non-uniformity) is stored beside the JSON as a little-endian float32 file named
// by its own SHA-256, which the JSON records and load() checks.
//
// Its id is the SHA-256 of the file's content without the id itself (the JSON with sorted
// keys, compact), so a run records exactly which calibration it used and an edited file is
// recognised (load() refuses an id that does not match the content). Files are written
// atomically: a temporary file in the same folder, fsync, rename, fsync of the folder.
//
// For a run, load_for_run() adds the policy: a missing file, one older than the validity or
// one made for another instrument is an error unless the run allows uncalibrated operation;
// then it gets the nominal geometry and no absolute scale (C = 1, every patch flagged
// kPatchRelative) and the record says why. A malformed file is always an error.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gonio/calibration/camera_model.h"
#include "gonio/calibration/gantry_calibration.h"
#include "gonio/calibration/gantry_model.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/calibration/sensor_calibration.h"
#include "gonio/calibration/white_reference.h"
#include "gonio/common/error.h"

namespace gonio::calibration {

struct CalibrationSet {
  static constexpr int kFormatVersion = 1;

  std::string id;                      // set by save() and load(); see the header comment
  std::string created_utc;             // "2026-12-13T13:10:05Z"; save() fills it when empty
  std::string instrument_name;         // e.g. "ref4-lab2"
  std::string instrument_config_hash;  // of the instrument configuration it was made with

  CameraIntrinsics intrinsics = CameraIntrinsics::reference();
  std::array<double, 9> intrinsics_stddev{};  // fx, fy, cx, cy, k1, k2, p1, p2, k3
  double intrinsics_rms_px = 0;
  GantryParameters gantry = GantryParameters::nominal();
  std::array<double, kGantryParameterCount> gantry_stderr{};
  GantryMask gantry_calibrated{};  // fitted by some step (else held nominal)
  double reprojection_rms_px = 0;  // the gantry fit's, over the board corners
  double mirror_rms_px = 0;        // the light arm's, over the highlight centroids

  // Everything of the SensorCalibration but its photon-transfer points (left empty by load).
  SensorCalibration sensor_calibration;
  const SensorCalibration& sensor() const { return sensor_calibration; }

  struct White {
    double constant = 1;
    double constant_sigma = 0;
    std::size_t pixels = 0;
    // The certificate (WhiteCertificate): R(0°/45°) and its standard uncertainty, or the
    // certified table's file and relative uncertainty; the standard's serial and the
    // certificate's date (empty: not stated). The keys not stated are left out of the file,
    // so a file written before they existed keeps its id.
    double reflectance_factor = 0.99;
    double reflectance_factor_sigma = 0;
    std::string table_file;  // the certified table, if one was used
    double table_relative_sigma = 0;
    std::string serial, certificate_date;
    // σ_R / R, or the table's relative σ.
    double certificate_relative_sigma() const {
      return table_file.empty() ? reflectance_factor_sigma / reflectance_factor
                                : table_relative_sigma;
    }
    // As WhiteCertificate::describe() says it.
    std::string describe_certificate() const {
      return calibration::describe_certificate(reflectance_factor, reflectance_factor_sigma,
                                               table_file, table_relative_sigma, serial,
                                               certificate_date);
    }
    std::vector<Joints> joints;                // the poses of the standard's frames
    double theta_i_deg = 0, theta_o_deg = 45;  // the nominal geometry at the centre
  } white;

  FlatFieldModel flat_field_model = FlatFieldModel::kCos4;
  FlatField flat_field;
  double v2_sigma = 0, v4_sigma = 0;

  // The geometric calibration's intrinsics, chain, standard errors and residuals.
  void set_geometry(const GeometricCalibration& geometry);

  // The white reference's results and its frames' poses into `white` (with the geometry at
  // the standard's centre from this set's gantry, so set that first) and the flat field.
  void set_white_reference(const WhiteReference& reference, const WhiteCertificate& certificate,
                           std::vector<Joints> joints);

  // The JSON without "id", and its hash.
  nlohmann::json content() const;
  std::string compute_id() const;
  // content() plus "id".
  nlohmann::json to_json() const;
  // Every key checked: the message names `origin`, the key and what is wrong. A dark offset
  // map is read from `folder` (an error when the file refers to one and folder is empty).
  static Result<CalibrationSet> from_json(const nlohmann::json& j, const std::string& origin,
                                          const std::string& folder = {});

  // Writes atomically, fills created_utc when empty and id; a dark offset map goes first, to
  // offset_map_file() in the same folder.
  Result<void> save(const std::string& path);
  // from_json() of the file, and the offset map read back from its folder and checked
  // against the recorded size and SHA-256.
  static Result<CalibrationSet> load(const std::string& path);

  // The offset map's file name ("dark-offset-map-<first 16 hex digits of its SHA-256>.f32"),
  // empty without a map.
  std::string offset_map_file() const;

  // Geometry, flat field, C with its standard error, and the sensor's PRNU.
  PipelineCalibration to_pipeline() const;
};

struct RunCalibrationOptions {
  std::string instrument_name;         // what the run is on
  std::string instrument_config_hash;  // empty: not checked
  std::chrono::seconds validity = std::chrono::hours(24 * 30);
  bool allow_uncalibrated = false;
  // The time to judge the age against (tests); unset: now.
  std::optional<std::chrono::system_clock::time_point> now;
};

// What a run uses and records.
struct RunCalibration {
  PipelineCalibration calibration;
  SensorCalibration sensor;  // for the bracket planner and the merge (empty when uncalibrated)
  std::string id;            // the calibration's id, or "uncalibrated"
  std::string note;          // why it is uncalibrated, when it is
  std::string white_standard;   // the certificate the scale rests on (White::describe_certificate)
  CalibrationSet::White white;  // the set's white reference record, certificate included
  bool uncalibrated = false;
};

Result<RunCalibration> load_for_run(const std::string& path, const RunCalibrationOptions& options);

// "YYYY-MM-DDTHH:MM:SSZ" ↔ time points (UTC).
std::string format_utc(std::chrono::system_clock::time_point t);
Result<std::chrono::system_clock::time_point> parse_utc(const std::string& text);

}  // namespace gonio::calibration
