// The calibration procedures as they run on the instrument (docs/calibration.md, "Running the
// calibration"): the gantry moved over motion::Gantry, the lamp and its shutter over
// drivers::LightSource, frames taken with drivers::Camera, and the holder's content changed
// by the caller through a MountRequest (an operator in the daemon, gonio-sim's control
// socket in the tests).
//
//   geometric  the chessboard at board_poses() (and, when given, a large board at
//              intrinsics poses), then the mirror scanned at mirror_scan_poses(), each frame
//              in an ROI where the initial chain expects the target, exposed from a pilot;
//              then calibrate_geometry()
//   sensor     the white standard at 0°/45°: a dark series behind the closed shutter and a
//              photon-transfer series (frame pairs) of a small ROI at the image centre,
//              where it is uniformly lit; then calibrate_sensor()
//   white      the white standard bracketed (capture_bracket with the pipeline's sample
//              mask) at each white pose, merged (merge_hdr), then measure_white_reference()
//
// calibrate_instrument() runs the three in that order and returns the calibration::CalibrationSet (which
// the caller saves). Every step logs one line: what, how many frames, the key numbers, the
// wall time and the instrument time (the gantry's moves and the exposures). Errors name the
// step, the pose and the frame. The lamp's shutter and power and the camera's ROI and
// exposure are restored on every exit path (the first error is returned).
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/calibration/calibration_set.h"
#include "gonio/acquisition/capture.h"
#include "gonio/calibration/chessboard.h"
#include "gonio/calibration/gantry_calibration.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/calibration/sensor_calibration.h"
#include "gonio/calibration/white_reference.h"
#include "gonio/common/error.h"

namespace gonio::motion {
class Gantry;
}
namespace gonio::drivers {
class LightSource;
}

namespace gonio::acquisition {

// What must be in the holder next, its surface where the sample's is.
enum class Mount {
  kLargeChessboard,  // the intrinsics board (15 × 12 squares of 5 mm on a 100 mm plate)
  kChessboard,       // the sample-sized board (11 × 8 squares of 4 mm)
  kMirror,           // the front-surface mirror
  kWhiteStandard,    // the white reference standard
  kSample,           // the sample, back in place after the calibration
};
std::string_view to_string(Mount mount);

// Called when the holder must carry `mount`; returns once it does (an error aborts the
// procedure, with the shutter restored). May be called with what is already mounted.
using MountRequest = std::function<Result<void>(Mount mount)>;

// One line per step for the run log.
using ProcedureLog = std::function<void(std::string_view line)>;

struct InstrumentDevices {
  motion::Gantry& gantry;
  drivers::LightSource& light;
  drivers::Camera& camera;
};

// How a target frame's exposure is found: a pilot at the last exposure used, then rescaled
// until the target's bright level (a high quantile of the ROI above the black level) is
// within [low, high] of the full well.
struct AutoExposureOptions {
  double initial_s = 0.01;
  double fill = 0.6;             // aim, of the full well
  double low = 0.4, high = 0.8;  // accepted
  double quantile = 0.995;       // the bright level: this quantile of the frame's pixels
  double full_well_dn = 4000;    // above black, in Mono12 DN (×16 for Mono16, ÷16 for Mono8)
  int max_frames = 5;            // per target frame, pilot included
  double min_s = 10e-6, max_s = 2;
};

struct GeometricProcedureOptions {
  // Step 2's board and poses (board_poses(): 24, the lamp 20° beyond the camera).
  calibration::ChessboardSpec board;
  std::vector<kinematics::Joints> board_poses = calibration::board_poses();
  // Step 1: the large board at these poses (those whose pattern the initial chain puts in
  // the frame); empty: the intrinsics come from step 2's views (no large board is mounted;
  // the sample-sized board covers the middle 40 % of the frame and pins the distortion
  // poorly, so fit it only when the lens needs it).
  calibration::ChessboardSpec large_board{15, 12, 0.005};
  std::vector<kinematics::Joints> intrinsics_poses = default_intrinsics_poses();
  // Step 3: the mirror at mirror_scan_poses(mirror_detector_deg, half span, step), the frames
  // whose predicted specular point is within kMirrorScanMaxOffsetM of the centre kept.
  std::vector<double> mirror_detector_deg = {-12, -25, -40, -55};
  double mirror_half_span_deg = 3;
  double mirror_step_deg = 1;
  double mirror_lamp_percent = 1;  // the lamp dimmed for the highlight
  int mirror_roi_half_px = 160;
  // The fits; gantry.initial and intrinsics.initial also predict where the targets appear
  // (the ROIs, which mirror frames to take).
  calibration::IntrinsicsOptions intrinsics;
  calibration::GantryCalibrationOptions gantry;
  calibration::MirrorScanOptions mirror;
  calibration::HighlightOptions highlight;
  int roi_margin_px = 60;  // around the predicted board image
  AutoExposureOptions board_exposure;
  AutoExposureOptions mirror_exposure{.initial_s = 0.4e-3, .quantile = 1.0};

  static std::vector<kinematics::Joints> default_intrinsics_poses();
  Result<void> validate() const;
};

struct SensorProcedureOptions {
  kinematics::Joints pose{0, -45, 0, 0};            // the white standard at 0°/45°
  Roi roi{576, 480, 128, 64};  // at the image centre; grown to the camera's steps
  std::vector<double> dark_exposures_s = {0.001, 0.1, 1.0};
  int dark_frames_each = 4;  // pairs give the temporal variance
  // The photon-transfer series: from a pilot at pilot_s, the time t_full that fills the well;
  // then `points` exposures from low_fraction · t_full to high_factor · t_full (geometric),
  // two frames each: enough beyond t_full for the variance's collapse.
  double pilot_s = 0.002;
  int points = 20;
  double low_fraction = 0.01;
  double high_factor = 2.5;
  double full_well_dn = 4000;  // above black, Mono12 DN, for the pilot's extrapolation
  calibration::PhotonTransferOptions photon_transfer;
  calibration::DarkModelOptions dark;

  Result<void> validate() const;
};

struct WhiteProcedureOptions {
  // The standard's poses: 0°/45° (add more to determine the flat field better).
  std::vector<kinematics::Joints> poses = {{0, -45, 0, 0}};
  calibration::WhiteCertificate certificate;
  calibration::WhiteReferenceOptions reference;
  calibration::BracketOptions bracket;
  calibration::MergeOptions merge;
  calibration::PipelineOptions pipeline;  // for the sample mask (the standard's size is reference's)
  int roi_margin_px = 16;    // around the mask's bounding box

  Result<void> validate() const;
};

struct InstrumentCalibrationOptions {
  std::string instrument_name;
  std::string instrument_config_hash;
  GeometricProcedureOptions geometric;
  SensorProcedureOptions sensor;
  WhiteProcedureOptions white;
  CaptureOptions capture;
  ProcedureLog log;  // may be empty
};

// The white reference with the poses it was measured at (the joints the encoders read).
struct WhiteMeasurement {
  calibration::WhiteReference reference;
  std::vector<kinematics::Joints> joints;
};

// The single steps (each restores the shutter, the lamp's power and the camera's ROI and
// exposure before it returns).
Result<calibration::GeometricCalibration> run_geometric_calibration(InstrumentDevices& devices,
                                                       const MountRequest& mount,
                                                       const GeometricProcedureOptions& options,
                                                       const CaptureOptions& capture = {},
                                                       const ProcedureLog& log = {});
Result<calibration::SensorCalibration> run_sensor_calibration(InstrumentDevices& devices,
                                                 const MountRequest& mount,
                                                 const SensorProcedureOptions& options,
                                                 const CaptureOptions& capture = {},
                                                 const ProcedureLog& log = {});
Result<WhiteMeasurement> run_white_reference(InstrumentDevices& devices, const MountRequest& mount,
                                             const calibration::InstrumentGeometry& geometry,
                                             const calibration::SensorCalibration& sensor,
                                             const WhiteProcedureOptions& options,
                                             const CaptureOptions& capture = {},
                                             const ProcedureLog& log = {});

// The smallest ROI the camera takes (`limits`, Camera::roi_limits()) that holds, with `margin_px`
// around, the pixels the pipeline uses at `joints` by geometry alone
// (calibration::Pipeline::sample_mask over the whole sensor): where to read the sample, or the
// standard. An error when no pixel is on it, or when the calibration's camera is not the
// camera's sensor.
Result<Roi> sample_roi(calibration::Pipeline& pipeline, const kinematics::Joints& joints,
                       const RoiLimits& limits, int margin_px = 16);

// Geometric, sensor, white reference; then the sample is mounted again. The gantry must be
// homed. The set's created_utc and id are filled by save().
Result<calibration::CalibrationSet> calibrate_instrument(InstrumentDevices& devices, const MountRequest& mount,
                                            const InstrumentCalibrationOptions& options);

}  // namespace gonio::acquisition
