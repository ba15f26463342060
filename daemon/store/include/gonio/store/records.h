// What the store keeps (docs/store.md has the tables): a run with its plan, provenance and
// calibration; its targets (a direction pair and the joints that reach it) with their
// state; per committed target its raw frames (metadata, and the cropped 16-bit image when
// retention keeps it) and its BRDF samples.
//
// Angles are degrees (docs/reference.md §2.1), times are UTC in ISO 8601 with milliseconds
// ("2024-05-01T12:00:00.123Z").
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/brdf/measured_sample.h"
#include "gonio/common/error.h"
#include "gonio/common/image.h"
#include "gonio/kinematics/geometry.h"

namespace gonio::store {

// The UTC time now, "YYYY-MM-DDTHH:MM:SS.mmmZ".
std::string utc_now();

enum class RunState { kCreated, kRunning, kPaused, kFinished, kAborted };
std::string_view to_string(RunState state);  // "created", "running", …
Result<RunState> parse_run_state(std::string_view text);

enum class TargetState { kPending, kDone, kFailed };
std::string_view to_string(TargetState state);  // "pending", "done", "failed"
Result<TargetState> parse_target_state(std::string_view text);

// What happens to raw frame files at commit: all kept, none kept (the frame rows with their
// metadata are always kept), or kept only for targets marked failed (for diagnosis).
enum class Retention { kAll, kNone, kFailedOnly };
std::string_view to_string(Retention retention);  // "all", "none", "failed-only"
Result<Retention> parse_retention(std::string_view text);

// The reject bits of a sample's flags: a sample with (flags & mask) != 0 is left out of a
// fit. The default is the pixel pipeline's kPatchRejectMask (calibration/pipeline.h:
// saturated, shadowed, grazing, too few pixels, negative) without its kPatchRelative, so
// that an uncalibrated run is fitted in relative units (tests/store/store_test.cc checks
// the two agree); a run records the mask it used.
inline constexpr std::uint16_t kDefaultRejectMask = 0x011B;

// One identified device of the instrument (camera, axis drive, light source).
struct DeviceIdentity {
  std::string role;  // "camera", "axis light", "light source", …
  std::string vendor, model, serial, firmware;
};

// Who measured what with what; stored with the run as JSON.
struct Provenance {
  std::string sample_id;
  std::string sample_description;
  std::string operator_name;
  // Where the sample's x axis (docs/reference.md §2.2) points: a marked edge, the brushing
  // direction, in the operator's words.
  std::string x_axis_orientation;
  std::string software_version;  // empty: this gonio's version
  std::vector<DeviceIdentity> devices;
  // The white standard the run's absolute scale rests on, as its calibration records it
  // (R or the certified table, their uncertainty, the standard's serial, the certificate's
  // date); empty for an uncalibrated run.
  std::string white_standard;
};
std::string provenance_to_json(const Provenance& p);
Result<Provenance> provenance_from_json(std::string_view json);

struct TargetSpec {
  double theta_i_deg = 0, phi_i_deg = 0, theta_o_deg = 0, phi_o_deg = 0;
  kinematics::Joints joints;
};

struct RunSpec {
  std::string plan;  // the plan as given (text); its SHA-256 is stored beside it
  Provenance provenance;
  std::string calibration_id;       // empty: uncalibrated; otherwise added with add_calibration
  std::vector<TargetSpec> targets;  // target index = position here
  std::uint16_t reject_mask = kDefaultRejectMask;
};

// One exposure of a target as the camera delivered it, and the region to keep.
struct FrameInput {
  int exposure_index = 0;  // 0, 1, … within the target's bracket
  double exposure_us = 0;
  double gain_db = std::numeric_limits<double>::quiet_NaN();      // NaN: no Gain feature
  double black_level = std::numeric_limits<double>::quiet_NaN();  // DN; NaN: none
  double monitor_a = std::numeric_limits<double>::quiet_NaN();    // monitor photodiode, A
  std::string utc;                                                // when it was exposed; empty: now
  // The image: `image_roi` is where it lies on the sensor, `pixels` its row-major values
  // (image_roi.width × image_roi.height).
  Roi image_roi;
  std::span<const std::uint16_t> pixels;
  // The part to keep (the sample's region), in sensor pixels, inside image_roi; an empty
  // crop keeps the whole image.
  Roi crop;
};

// A reference measured during a run, between its targets: "dark" (shutter closed) or "white"
// (the white standard mounted). before_target is the index of the target measured next, or
// the run's target count for the one at the end. summary is JSON, its keys the engine's
// (docs/daemon.md, "References").
struct ReferenceMeasurement {
  std::int64_t run = 0;
  std::string kind;
  int before_target = 0;
  std::string utc;
  std::string summary;
};

struct TargetCommit {
  int target = 0;           // its index in the run
  std::string started_utc;  // when the target began (the move); empty: now
  std::vector<FrameInput> frames;
  std::vector<brdf::MeasuredSample> samples;
  // Reference measurements made for this target (a dark reference at its pose, before its
  // exposures), stored in the same transaction: both or neither.
  std::vector<ReferenceMeasurement> references;
};

struct RunInfo {
  std::int64_t id = 0;
  std::string uuid;
  RunState state = RunState::kCreated;
  std::string plan, plan_sha256;
  std::string calibration_id;  // empty: none
  Provenance provenance;
  std::string software_version;
  std::uint16_t reject_mask = kDefaultRejectMask;
  std::string created_utc, started_utc, finished_utc;  // empty until they happen
  int targets = 0, done = 0, failed = 0;
};

struct TargetInfo {
  int index = 0;
  TargetSpec spec;
  TargetState state = TargetState::kPending;
  int attempts = 0;
  std::string error;  // of the last failed attempt
  std::string started_utc, committed_utc;
};

struct FrameInfo {
  int target = 0, attempt = 0, exposure_index = 0;
  double exposure_us = 0, gain_db = 0, black_level = 0, monitor_a = 0;  // NaN: none
  Roi roi;           // the kept region on the sensor
  std::string file;  // relative to the frames folder; empty when not retained
  std::string sha256;
  std::int64_t bytes = 0;
  std::string utc;
};

struct Event {
  std::int64_t run = 0;  // 0: the store itself
  std::optional<int> target;
  std::string utc, kind, message;
};

}  // namespace gonio::store
