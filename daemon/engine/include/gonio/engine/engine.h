// RunEngine: goniod's run engine (docs/daemon.md). It owns the instrument (gantry, light
// source, camera), the store's one writer and the calibration, and runs the queue of sweep
// plans on its own worker thread:
//
//   per run     plan → targets in the planned visiting order, stored once (store::RunSpec)
//   per target  move → settle → expose (HDR bracket) → pipeline → commit (one transaction)
//
// and everything the Control interface (control.h) asks of it from other threads: pause at
// the next target boundary or at once, resume, abort, emergency stop, operator waits,
// suspenders (the lamp off, its monitor out of band, an axis fault: the run pauses itself
// and, if so configured, resumes when the condition clears), homing, single moves and
// captures, the calibration procedure.
//
// A restarted engine resumes the run that was running at the first uncommitted target of
// the store (no sample lost, none duplicated) and queues the runs that were waiting.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "gonio/acquisition/capture.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/common/error.h"
#include "gonio/engine/control.h"
#include "gonio/engine/nominal_sensor.h"
#include "gonio/instrument/instrument_config.h"
#include "gonio/store/store.h"

namespace gonio::engine {

// Conditions under which a run pauses itself (docs/daemon.md, "Suspenders").
struct SuspenderOptions {
  bool lamp_off = true;  // the light source reports its lamp off
  // The monitor photodiode's band, amperes; unset: not watched.
  std::optional<double> monitor_min_a, monitor_max_a;
  bool axis_fault = true;               // an axis reports a fault (else the run faults at once)
  bool auto_resume = true;              // resume by itself once the condition has cleared
  std::chrono::milliseconds poll{500};  // how often a suspended run rechecks, wall time
};

struct EngineOptions {
  instrument::InstrumentConfig instrument;
  std::string instrument_name = "ref4";  // recorded with runs and calibrations
  std::string instrument_config_hash;    // SHA-256 of the configuration file's text
  // The daemon's folder. Defaults below are inside it.
  std::string state_dir;
  std::string store_path;        // empty: <state_dir>/gonio.sqlite
  store::StoreOptions store;     // retention, disk reserve
  std::string calibration_path;  // empty: <state_dir>/calibration/calibration.json
  std::chrono::seconds calibration_validity = std::chrono::hours(24 * 30);
  calibration::PipelineOptions pipeline;
  acquisition::CaptureOptions capture;  // frame_timeout: the camera's configured timeout
  SuspenderOptions suspenders;
  // A target whose measurement fails this many times in a row is marked failed (with its
  // error) and the run goes on with the next.
  int target_attempts = 3;
  bool resume_on_start = true;  // resume a run that was running when the daemon stopped
  bool home_on_start = true;    // home the gantry when the engine starts (else on first need)

  // Added with the engine (docs/daemon.md):
  calibration::MergeOptions merge;  // how each bracket is merged (hdr.h)
  int roi_margin_px = 16;           // read the camera this far around the sample's pixels
  bool lamp_on_at_start = true;     // switch the lamp on when the engine starts
  // What calibrate() runs; the engine fills in the instrument's name and configuration hash,
  // the capture options and the log.
  acquisition::InstrumentCalibrationOptions calibration_procedure;

  Result<void> validate() const;
};

class RunEngine : public Control {
 public:
  // Opens the store (creating it), the devices, loads the calibration when there is one,
  // and starts the worker; resumes or queues the store's unfinished runs.
  static Result<std::unique_ptr<RunEngine>> open(EngineOptions options);
  // Stops the worker at the next safe point (as pause-now would: nothing committed is lost,
  // the interrupted target is measured again at the next start), closes the shutter.
  ~RunEngine() override;

  Status status() const override;
  Result<std::vector<DeviceInfo>> devices() override;
  EventBus& events() override;

  Result<SubmitResult> submit(const SubmitRequest& request) override;
  Result<void> pause(PauseMode mode) override;
  Result<void> resume() override;
  Result<void> abort(std::optional<std::int64_t> run = {}) override;
  Result<void> emergency_stop() override;
  Result<void> reset() override;
  Result<void> continue_(const std::string& request_id) override;

  Result<void> home() override;
  Result<kinematics::Joints> move(const MoveRequest& request) override;
  Result<CaptureResult> capture(const CaptureRequest& request) override;
  Result<void> calibrate(const CalibrateRequest& request) override;

  const std::string& store_path() const;

  // Added with the engine: the lamp's power, from any thread (the light source serialises its
  // exchanges). Switching it off during a run trips the lamp suspender; on again (after its
  // warm-up) clears it. kNotReady when the instrument has no light source.
  Result<void> set_lamp(bool on);

  struct Impl;  // engine/src/engine_impl.h

 private:
  explicit RunEngine(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gonio::engine
