// What the daemon's API drives (docs/api.md): the run engine seen from outside, as an
// interface, so that the HTTP layer (api/) depends on what the engine promises and not on
// how it keeps its threads. engine::RunEngine (engine.h) implements it over the instrument.
//
// Every call is safe from any thread and returns promptly: work that takes instrument time
// (a run, homing, a calibration) is started and then reported through status() and the
// event stream (events.h). A call that the current state does not allow (pause while idle,
// submit while faulted, move while running) returns kNotReady with a message that names the
// state; a bad argument returns kInvalidArgument naming the field; neither changes anything.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/calibration/white_reference.h"
#include "gonio/common/error.h"
#include "gonio/kinematics/direction.h"
#include "gonio/kinematics/geometry.h"

namespace gonio::engine {

class EventBus;

// idle → homing → idle; idle → running ⇄ paused; running|paused → aborting → idle;
// idle → calibrating (a calibration procedure, with its operator waits) → idle;
// any → faulted (an axis fault, an emergency stop, a device lost) → idle by reset().
enum class EngineState { kIdle, kHoming, kCalibrating, kRunning, kPaused, kAborting, kFaulted };
std::string_view to_string(EngineState state);  // "idle", "homing", …

// Where a pause takes effect: after the target being measured is committed, or at once (the
// axes stopped, the shutter closed, the interrupted target measured again from its move on
// resume; nothing of it was committed).
enum class PauseMode { kAtBoundary, kNow };

// The stage of the target being measured.
enum class TargetStage { kMove, kSettle, kExpose, kPipeline, kCommit };
std::string_view to_string(TargetStage stage);  // "move", "settle", "expose", …

// A step that needs a person: the run (or the calibration) waits, paused, until continue_()
// with this id. `what` is machine-readable ("mount:white_standard", "mount:sample",
// "mount:chessboard", …), `message` the sentence for people.
struct OperatorRequest {
  std::string id;
  std::string what;
  std::string message;
  std::string since_utc;
};

// Why the run paused itself (a suspender: the lamp off, its monitor out of band, an axis
// fault, the disk's reserve reached) and whether it resumes by itself when that clears.
struct Suspension {
  std::string reason;
  std::string since_utc;
  bool auto_resume = false;
};

struct CurrentTarget {
  int index = 0;  // in the run
  TargetStage stage = TargetStage::kMove;
  kinematics::DirectionPair pair;  // sample frame, degrees
  kinematics::Joints joints;       // the pose it is measured at
};

struct RunProgress {
  std::int64_t run = 0;  // the store's run id
  std::string uuid;
  std::string sample_id;
  int targets = 0, done = 0, failed = 0;
  std::optional<CurrentTarget> current;
  double elapsed_s = 0;  // wall time since the run (re)started
  double eta_s = 0;      // the planner's estimate of what remains, scaled by the pace so far
};

struct QueuedRun {
  std::int64_t run = 0;
  std::string uuid;
  std::string sample_id;
  int targets = 0;
  std::string submitted_utc;
};

struct Status {
  EngineState state = EngineState::kIdle;
  std::string since_utc;  // when it entered `state`
  bool homed = false;
  std::string calibration_id;  // what new runs use; empty: none loaded
  std::optional<RunProgress> run;
  std::vector<QueuedRun> queue;  // waiting after the current run, in order
  std::optional<OperatorRequest> waiting;
  std::optional<Suspension> suspended;
  std::string fault;  // why it is faulted; empty otherwise
};

// A plan to run (plan/plan_file.h). `plan_name` is the file name it had (for messages and
// the store); `files` are the files it refers to (a list plan's sample file), by the name
// the plan uses, since the daemon may not see the client's folders.
struct SubmitRequest {
  std::string plan_text;
  std::string plan_name = "plan.toml";
  std::map<std::string, std::string> files;
  bool allow_uncalibrated = false;  // run without a calibration: relative units, flagged
};

struct SubmitResult {
  std::int64_t run = 0;
  std::string uuid;
  int targets = 0;      // reachable ones, the run's targets
  int unreachable = 0;  // left out, with their reasons in `unreachable_report`
  std::string unreachable_report;
  double estimate_s = 0;   // the planner's duration estimate
  int queue_position = 0;  // 0: starts now
};

// A move outside a run: a direction pair (sample frame) or joints.
struct MoveRequest {
  std::optional<kinematics::DirectionPair> pair;
  std::optional<kinematics::Joints> joints;
};

// One frame outside a run, at the current pose.
struct CaptureRequest {
  double exposure_us = 10000;
  bool dark = false;  // with the shutter closed
};

struct CaptureResult {
  double exposure_us = 0;  // as applied
  double monitor_a = 0;
  int width = 0, height = 0;
  double min_dn = 0, max_dn = 0, mean_dn = 0;
  std::size_t saturated = 0;
  std::string utc;
  std::string png;  // the frame as a 16-bit PNG (bytes)
};

// A calibration procedure (calibration/procedure.h) run as a job: it asks for each mount
// through an OperatorRequest and saves the set where the daemon keeps its calibration.
struct CalibrateRequest {
  std::string instrument_name;  // empty: the configuration's
  // The white standard's certificate, instead of the configuration's
  // ([daemon.calibration.white_standard]); unset: the configuration's.
  std::optional<calibration::WhiteCertificate> white_standard;
};

struct DeviceInfo {
  std::string name;  // "light", "detector", "tilt", "azimuth", "light source", "camera"
  std::string kind;  // "axis", "light", "camera"
  std::string vendor, model, serial, firmware;
  std::optional<double> position_deg;  // axes
  std::optional<bool> homed;           // axes
  std::string state;                   // "ok", or the fault as the device reports it
};

class Control {
 public:
  virtual ~Control() = default;

  virtual Status status() const = 0;
  virtual Result<std::vector<DeviceInfo>> devices() = 0;
  virtual EventBus& events() = 0;

  // Validates and plans a sweep, stores it as a new run and queues it (it starts at once
  // when nothing runs). A bad plan is refused before anything is stored or moves.
  virtual Result<SubmitResult> submit(const SubmitRequest& request) = 0;
  virtual Result<void> pause(PauseMode mode) = 0;
  virtual Result<void> resume() = 0;
  // The current run (run = nullopt or its id) or a queued one; the axes stop, the shutter
  // closes, what was committed stays.
  virtual Result<void> abort(std::optional<std::int64_t> run = {}) = 0;
  // Stops every axis at once and closes the shutter: faulted until reset(). This is the
  // software's stop, no substitute for the instrument's hardware safety circuit.
  virtual Result<void> emergency_stop() = 0;
  virtual Result<void> reset() = 0;
  // The operator has done what `request_id` asked.
  virtual Result<void> continue_(const std::string& request_id) = 0;

  virtual Result<void> home() = 0;
  virtual Result<kinematics::Joints> move(const MoveRequest& request) = 0;
  virtual Result<CaptureResult> capture(const CaptureRequest& request) = 0;
  virtual Result<void> calibrate(const CalibrateRequest& request) = 0;
};

}  // namespace gonio::engine
