// The run engine's insides (docs/daemon.md): what RunEngine::Impl holds and which thread
// may touch what.
//
//  - Fixed after open(): the options, the devices, their identities, the paths.
//  - The worker thread (worker.cc) owns the instrument: every move, exposure, homing and
//    calibration happens there, and so does everything under "worker only".
//  - `mutex` guards the shared part: the status snapshot that status() copies, the requests
//    that Control calls leave for the worker (pause, resume, abort, reset, continue, jobs),
//    and the calibration for new runs. Control calls take it briefly and never wait for the
//    instrument; the worker takes it between steps and never holds it across a device call.
//  - `store_mutex` serialises the store (one writer, used from one thread at a time): the
//    worker's commits, submit()'s create_run and abort() of a queued run.
//  - Two things reach the devices from the calling thread because they must not wait:
//    emergency_stop() (Gantry::emergency_stop and the shutter) and the stop requests of
//    pause-now and abort (Gantry::request_stop, an atomic flag). The light source, the axis
//    drivers (devices()) and the gantry's stop paths serialise their own exchanges.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gonio/calibration/calibration_set.h"
#include "gonio/drivers/camera.h"
#include "gonio/drivers/light_source.h"
#include "gonio/engine/engine.h"
#include "gonio/engine/events.h"
#include "gonio/instrument/instrument.h"
#include "gonio/store/store.h"
#include "run_context.h"
#include "target_attempt.h"
#include "structured_log.h"

namespace gonio::engine {

struct RunEngine::Impl {
  explicit Impl(EngineOptions o) : options(std::move(o)) {}

  // ---- fixed after open() ----
  EngineOptions options;
  std::string store_path, calibration_path, plans_dir;
  EventBus events;
  std::unique_ptr<instrument::Instrument> instrument;
  drivers::Camera* camera = nullptr;              // the instrument's
  drivers::LightSource* light = nullptr;          // null: the instrument has none
  std::vector<store::DeviceIdentity> identities;  // for the runs' provenance
  std::vector<DeviceInfo> device_identities;      // devices() adds the live state
  Roi full_sensor;
  RoiLimits roi_limits;  // the camera's at open (a run reads them in its own format)
  motion::Gantry& gantry() { return instrument->gantry(); }

  // ---- the store: one thread at a time ----
  std::mutex store_mutex;
  std::optional<store::Store> store;

  // ---- shared, under `mutex` ----
  mutable std::mutex mutex;
  std::condition_variable wake;
  Status status;
  std::optional<calibration::RunCalibration> calibration;  // for new runs; nullopt: none
  std::string calibration_json;                            // its set's JSON, for the store
  std::string calibration_note;                            // why none is loaded
  // What Control calls ask of the worker, taken by the worker at its next step.
  struct Requests {
    std::optional<PauseMode> pause;
    bool resume = false;
    bool abort = false;  // of the current run (or the calibration)
    std::optional<std::string> continued;  // the request id continue_() was given
  } requests;
  bool operator_paused = false;  // paused by pause(), not only suspended
  bool stopping = false;
  std::deque<std::function<void()>> jobs;
  std::uint64_t next_request_id = 1;
  std::chrono::steady_clock::time_point run_started;    // of the current run, for elapsed_s
  SuspendCause suspension_cause = SuspendCause::kLamp;  // of status.suspended
  // The step in progress should end at once (pause-now, abort, emergency stop, shutdown):
  // the monitor reads of capture fail and the gantry's stop request is set with it.
  std::atomic<bool> interrupt{false};

  // ---- worker only ----
  std::unique_ptr<RunContext> run;
  std::atomic<bool> needs_homing{false};  // also set by emergency_stop() and reset()
  std::chrono::steady_clock::time_point next_suspender_check{};
  std::uint64_t reserve_needed_bytes = 0;  // of the commit the disk reserve refused
  std::thread worker;

  // engine.cc
  void publish(Event e) { events.publish(std::move(e)); }
  void log(spdlog::level::level_enum level, const LogLine& line, std::optional<std::int64_t> run,
           std::optional<int> target);
  // With `mutex` held: the state, its time, a "state" event and a log line.
  void set_state_locked(EngineState to, const std::string& reason);
  void set_state(EngineState to, const std::string& reason) {
    std::lock_guard lock(mutex);
    set_state_locked(to, reason);
  }
  EngineState state() const {
    std::lock_guard lock(mutex);
    return status.state;
  }
  // With `mutex` held: the interruption has been handled (not after an emergency stop).
  void consume_interrupt_locked();
  Result<void> load_calibration();  // for new runs, from calibration_path
  void close_shutter();

  // worker.cc: the loop, and one step of it per engine state (each takes the worker's lock
  // on `mutex` and may release it to work)
  void worker_main();
  void step_faulted(std::unique_lock<std::mutex>& lock);
  void step_with_run(std::unique_lock<std::mutex>& lock);
  void step_paused(std::unique_lock<std::mutex>& lock);
  void step_running(std::unique_lock<std::mutex>& lock);
  void step_idle(std::unique_lock<std::mutex>& lock);
  void run_remaining_jobs();  // at shutdown
  void pause_in_store();      // the current run's state in the store: paused
  void restore_runs();  // at open(): the store's unfinished runs
  void start_next_run();
  void step_run();  // one target of the running run, and what its outcome means
  bool ready_for_next_target();
  void end_of_targets();
  void target_committed(int index, const TargetAttempt& attempt);
  void target_failed(int index, const TargetAttempt& attempt);
  void enter_pause();
  void resume_run(const std::string& how);
  void recheck_suspension(bool by_request);
  void fault(const std::string& reason);
  void abort_run(const std::string& reason);
  void finish_run();
  void do_reset_locked();
  Result<void> home_gantry(const std::string& why);
  // The lamp, its monitor's band and (between targets) the axes; an error when a device does
  // not answer.
  Result<std::optional<Tripped>> check_suspenders(bool axes);
  void suspend(const Tripped& why);
  void update_progress_locked();

  // measure_target.cc
  class TargetMeasurement;  // one attempt's steps
  TargetAttempt measure_target(int index);
  acquisition::MonitorReader monitor();

  // references.cc (worker; docs/daemon.md, "References")
  // The white reference due before target `index` (the plan's white_every), if it is not
  // stored yet: the operator mounts the white standard, it is measured at the calibration's
  // poses, the sample is mounted again; stored at once. Moves the gantry.
  Result<void> white_reference_before(int index);
  // The dark reference due before target `index` (at its pose and ROI, after its move), or
  // nullopt when none is due or it is stored already. It goes into the target's commit.
  Result<std::optional<store::ReferenceMeasurement>> dark_reference_before(int index);
  // The run's sensor calibration and bracket planner for target `index`: the latest dark
  // reference before it applied (`fresh`, just measured, or a stored one).
  Result<void> use_dark_for(int index, const store::ReferenceMeasurement* fresh);
  // After the last target: the end references. false when interrupted (run it again later).
  Result<bool> end_references();
  // A reference the store now holds: kept in the run's context, published as an event.
  void reference_stored(const store::ReferenceMeasurement& ref);
  // Asks the operator to mount `m` (calibration and references).
  Result<void> ask_to_mount(acquisition::Mount m,
                            const acquisition::InstrumentCalibrationOptions& procedure);

  // adaptive_run.cc (worker): at the end of an adaptive run's pilot, choose the rest of its
  // targets and append them as batch 1. true: targets were added (the run goes on); false:
  // nothing to add (not adaptive, batch 1 stored already, or nothing chosen). An error of
  // kInvalidArgument is the choice's (the run is aborted), others the store's (a fault).
  Result<bool> extend_adaptive_run();

  // run_context.cc (worker, with the store lock)
  Result<std::unique_ptr<RunContext>> make_run_context(const store::RunInfo& info);

  // jobs.cc (on the worker)
  void job_home(const std::string& why);
  Result<kinematics::Joints> job_move(const MoveRequest& request);
  Result<CaptureResult> job_capture(const CaptureRequest& request);
  void job_calibrate(const CalibrateRequest& request);
  Result<void> wait_for_operator(const std::string& what, const std::string& message);
  // Runs `work` on the worker and waits for its result (move, capture). At shutdown the
  // worker runs what is left, which then fails at once (the gantry's stop is requested).
  template <typename T>
  Result<T> on_worker(std::function<Result<T>()> work) {
    auto promise = std::make_shared<std::promise<Result<T>>>();
    auto done = promise->get_future();
    {
      std::lock_guard lock(mutex);
      jobs.push_back([promise, work = std::move(work)] { promise->set_value(work()); });
    }
    wake.notify_all();
    return done.get();
  }

  // submit.cc (caller's thread)
  Result<SubmitResult> submit(const SubmitRequest& request);
  Result<void> accepting_runs() const;
  Result<void> store_and_queue(const store::RunSpec& spec, const calibration::RunCalibration* cal,
                               const std::string& cal_json, const std::string& folder_name,
                               const std::string& sample_id, SubmitResult& result);
};

}  // namespace gonio::engine
