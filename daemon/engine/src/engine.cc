// RunEngine: open() and the Control calls. Each call checks the state under the mutex, leaves
// a request for the worker (worker.cc) and wakes it; nothing here waits for the instrument,
// except move() and capture(), which are answered when done, and emergency_stop(), which
// stops the axes and closes the shutter from the calling thread (engine_impl.h).
#include "gonio/engine/engine.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "engine_impl.h"
#include "store_rows.h"
#include "gonio/engine/events.h"
#include "gonio/store/records.h"

namespace gonio::engine {
namespace {

tl::unexpected<Error> not_ready(EngineState state, std::string_view what) {
  return make_error(ErrorCode::kNotReady, "{}: the engine is {}", what, to_string(state));
}

DeviceInfo device_info(std::string name, std::string kind, std::string vendor, std::string model,
                       std::string serial, std::string firmware) {
  DeviceInfo d;
  d.name = std::move(name);
  d.kind = std::move(kind);
  d.vendor = std::move(vendor);
  d.model = std::move(model);
  d.serial = std::move(serial);
  d.firmware = std::move(firmware);
  d.state = "ok";
  return d;
}

}  // namespace

// ---- Impl helpers shared by the worker and the calls ----

void RunEngine::Impl::log(spdlog::level::level_enum level, const LogLine& line,
                          std::optional<std::int64_t> run_id, std::optional<int> target) {
  LogLine full = line;
  if (run_id) full.add("run", *run_id);
  if (target) full.add("target", *target);
  spdlog::log(level, "{}", full.str());
  Event e;
  e.kind = "log";
  e.run = run_id;
  e.target = target;
  e.message = full.str();
  e.data = {{"level", std::string(spdlog::level::to_string_view(level).data(),
                                  spdlog::level::to_string_view(level).size())},
            {"line", full.str()}};
  events.publish(std::move(e));
}

void RunEngine::Impl::set_state_locked(EngineState to, const std::string& reason) {
  const EngineState from = status.state;
  if (from == to) return;
  status.state = to;
  status.since_utc = store::utc_now();
  const std::optional<std::int64_t> run_id =
      status.run ? std::optional<std::int64_t>(status.run->run) : std::nullopt;
  Event e;
  e.kind = "state";
  e.run = run_id;
  e.message = fmt::format("{} -> {}: {}", to_string(from), to_string(to), reason);
  e.data = {{"from", to_string(from)}, {"to", to_string(to)}, {"reason", reason}};
  events.publish(std::move(e));
  log(spdlog::level::info,
      LogLine("state").add("from", to_string(from)).add("to", to_string(to)).add("reason", reason),
      run_id, std::nullopt);
}

void RunEngine::Impl::consume_interrupt_locked() {
  if (status.state == EngineState::kFaulted) return;  // an emergency stop stays latched
  interrupt = false;
  gantry().clear_stop_request();
}

void RunEngine::Impl::close_shutter() {
  if (light == nullptr) return;
  if (auto closed = light->set_shutter(false); !closed) {
    log(spdlog::level::err, LogLine("shutter_close_failed").add("error", closed.error().message),
        std::nullopt, std::nullopt);
  }
}

Result<void> RunEngine::Impl::load_calibration() {
  calibration::RunCalibrationOptions o;
  o.instrument_name = options.instrument_name;
  o.instrument_config_hash = options.instrument_config_hash;
  o.validity = options.calibration_validity;
  auto loaded = calibration::load_for_run(calibration_path, o);
  std::string json;
  if (loaded) {
    auto set = calibration::CalibrationSet::load(calibration_path);
    if (!set)
      loaded = make_error(std::move(set).error());
    else
      json = set->to_json().dump();
  }
  std::lock_guard lock(mutex);
  if (!loaded) {
    calibration.reset();
    calibration_json.clear();
    calibration_note = loaded.error().message;
    status.calibration_id.clear();
    const bool malformed = loaded.error().code != ErrorCode::kNotReady;
    log(malformed ? spdlog::level::err : spdlog::level::info,
        LogLine("calibration_none").add("reason", calibration_note), std::nullopt, std::nullopt);
    if (malformed) return make_error(Error(loaded.error()));
    return {};
  }
  calibration = std::move(*loaded);
  calibration_json = std::move(json);
  calibration_note.clear();
  status.calibration_id = calibration->id;
  log(spdlog::level::info,
      LogLine("calibration_loaded").add("id", calibration->id).add("path", calibration_path),
      std::nullopt, std::nullopt);
  return {};
}

// ---- EngineOptions ----

Result<void> EngineOptions::validate() const {
  if (state_dir.empty())
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: state_dir is empty: it must name "
                      "the daemon's folder");
  if (instrument_name.empty())
    return make_error(ErrorCode::kInvalidArgument, "engine: instrument_name is empty");
  if (target_attempts < 1 || target_attempts > 100)
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: target_attempts = {}: must be within 1 … 100", target_attempts);
  if (roi_margin_px < 0 || roi_margin_px > 512)
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: roi_margin_px = {}: must be within 0 … 512", roi_margin_px);
  if (calibration_validity.count() <= 0)
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: calibration_validity = {} s: must be > 0",
                      calibration_validity.count());
  if (suspenders.poll.count() < 1 || suspenders.poll > std::chrono::minutes(10))
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: suspenders.poll = {} ms: must be within 1 ms … 10 min",
                      suspenders.poll.count());
  for (const auto& [name, v] : {std::pair{"suspenders.monitor_min_a", suspenders.monitor_min_a},
                                std::pair{"suspenders.monitor_max_a", suspenders.monitor_max_a}}) {
    if (v && !(std::isfinite(*v) && *v >= 0))
      return make_error(ErrorCode::kInvalidArgument,
                        "engine: {} = {}: must be a finite "
                        "current ≥ 0 A",
                        name, *v);
  }
  if (suspenders.monitor_min_a && suspenders.monitor_max_a &&
      !(*suspenders.monitor_min_a < *suspenders.monitor_max_a))
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: suspenders.monitor_min_a = {} A must be below monitor_max_a = {} A",
                      *suspenders.monitor_min_a, *suspenders.monitor_max_a);
  if (capture.frame_timeout.count() <= 0)
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: capture.frame_timeout = {} ms: must be > 0",
                      capture.frame_timeout.count());
  GONIO_TRY(pipeline.validate());
  GONIO_TRY(merge.validate());
  if (instrument.camera) GONIO_TRY(instrument.camera->datasheet.validate());
  return {};
}

// ---- open and close ----

Result<std::unique_ptr<RunEngine>> RunEngine::open(EngineOptions options) {
  GONIO_TRY(options.validate());
  auto impl = std::make_unique<Impl>(std::move(options));
  Impl& m = *impl;
  const EngineOptions& o = m.options;
  namespace fs = std::filesystem;
  m.store_path =
      o.store_path.empty() ? (fs::path(o.state_dir) / "gonio.sqlite").string() : o.store_path;
  m.calibration_path = o.calibration_path.empty()
                           ? (fs::path(o.state_dir) / "calibration" / "calibration.json").string()
                           : o.calibration_path;
  m.plans_dir = (fs::path(o.state_dir) / "plans").string();
  for (const std::string& dir :
       {o.state_dir, m.plans_dir, fs::path(m.calibration_path).parent_path().string()}) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec)
      return make_error(ErrorCode::kIo, "engine: cannot create the folder {}: {}", dir,
                        ec.message());
  }

  auto st = store::Store::open(m.store_path, o.store);
  if (!st) return make_error(std::move(st).error().with_context("engine: opening the store"));
  m.store.emplace(std::move(*st));

  if (!o.instrument.camera)
    return make_error(ErrorCode::kInvalidArgument,
                      "engine: {}: the configuration has no [camera]: runs need one",
                      o.instrument.origin);
  instrument::Instrument::Parts parts;
  parts.require_camera = true;
  auto inst = instrument::Instrument::open(o.instrument, parts);
  if (!inst) return make_error(std::move(inst).error().with_context("engine: the instrument"));
  m.instrument = std::move(*inst);
  m.camera = m.instrument->camera();
  m.light = m.instrument->light();
  // The frame timeout is the camera's configured one (the configuration knows the camera).
  m.options.capture.frame_timeout =
      std::max(m.options.capture.frame_timeout, m.instrument->config().camera->timeout);

  // Identities, once: the runs' provenance and devices().
  auto cam_id = m.camera->identity();
  if (!cam_id) return make_error(std::move(cam_id).error().with_context("engine: the camera"));
  auto limits = m.camera->roi_limits();
  if (!limits)
    return make_error(std::move(limits).error().with_context("engine: the camera's ROI rules"));
  m.roi_limits = *limits;
  m.full_sensor = {limits->x.offset_min, limits->y.offset_min, limits->x.size_max(),
                   limits->y.size_max()};
  m.identities.push_back(
      {"camera", cam_id->vendor, cam_id->model, cam_id->serial, cam_id->device_version});
  m.device_identities.push_back(device_info("camera", "camera", cam_id->vendor, cam_id->model,
                                            cam_id->serial, cam_id->device_version));
  if (m.light != nullptr) {
    auto idn = m.light->identify();
    if (!idn) return make_error(std::move(idn).error().with_context("engine: the light source"));
    m.identities.push_back({"light source", idn->maker, idn->model, idn->serial, idn->version});
    m.device_identities.push_back(
        device_info("light source", "light", idn->maker, idn->model, idn->serial, idn->version));
    if (o.lamp_on_at_start) {
      if (auto on = m.light->set_lamp(true); !on)
        return make_error(std::move(on).error().with_context("engine: switching the lamp on"));
    }
    if (auto closed = m.light->set_shutter(false); !closed)
      return make_error(std::move(closed).error().with_context("engine: closing the shutter"));
  }
  for (std::size_t i = 0; i < kinematics::kJointCount; ++i) {
    motion::AxisMotion& a = m.gantry().axis(i);
    m.identities.push_back({"axis " + a.name(), "", a.driver().describe(), "", ""});
    m.device_identities.push_back(device_info(a.name(), "axis", "", a.driver().describe(), "", ""));
  }
  if (auto pos = m.gantry().position(); !pos)
    return make_error(std::move(pos).error().with_context("engine: reading the axes"));
  bool homed = true;
  for (std::size_t i = 0; i < kinematics::kJointCount; ++i)
    homed = homed && m.gantry().axis(i).homed();

  if (auto cal = m.load_calibration(); !cal) {
    // A malformed calibration file is reported and not used; the daemon still starts.
  }
  {
    std::lock_guard lock(m.mutex);
    m.status.since_utc = store::utc_now();
    m.status.homed = homed;
  }
  m.log(spdlog::level::info,
        LogLine("engine_open")
            .add("store", m.store_path)
            .add("instrument", o.instrument_name)
            .add("homed", homed)
            .add("calibration", m.status.calibration_id.empty() ? "none" : m.status.calibration_id),
        std::nullopt, std::nullopt);
  m.restore_runs();
  m.worker = std::thread([&m] { m.worker_main(); });
  return std::unique_ptr<RunEngine>(new RunEngine(std::move(impl)));
}

RunEngine::RunEngine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

RunEngine::~RunEngine() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    m.stopping = true;
    m.interrupt = true;
    m.gantry().request_stop();
  }
  m.wake.notify_all();
  if (m.worker.joinable()) m.worker.join();
  m.close_shutter();
  m.log(spdlog::level::info, LogLine("engine_closed"), std::nullopt, std::nullopt);
  m.events.close();
}

// ---- Control ----

Status RunEngine::status() const {
  const Impl& m = *impl_;
  std::lock_guard lock(m.mutex);
  Status s = m.status;
  if (s.run)
    s.run->elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - m.run_started).count();
  return s;
}

EventBus& RunEngine::events() {
  return impl_->events;
}
const std::string& RunEngine::store_path() const {
  return impl_->store_path;
}

Result<std::vector<DeviceInfo>> RunEngine::devices() {
  Impl& m = *impl_;
  std::vector<DeviceInfo> out;
  // The drivers serialise their own exchanges, so reading them here, beside the worker's
  // moves, is safe (engine_impl.h); the motion layer's state is not touched.
  for (std::size_t i = 0; i < kinematics::kJointCount; ++i) {
    motion::AxisMotion& a = m.gantry().axis(i);
    DeviceInfo d;
    for (const DeviceInfo& known : m.device_identities)
      if (known.kind == "axis" && known.name == a.name()) d = known;
    auto s = a.driver().status();
    if (!s) {
      d.state = s.error().message;
    } else {
      d.position_deg = s->encoder_deg;
      d.homed = s->homed;
      d.state = s->fault ? fmt::format("fault: {} (code {})", s->fault_text, s->fault_code) : "ok";
    }
    out.push_back(std::move(d));
  }
  for (const DeviceInfo& known : m.device_identities) {
    if (known.kind == "axis") continue;
    DeviceInfo d = known;
    if (known.kind == "light" && m.light != nullptr) {
      auto on = m.light->lamp_on();
      auto open = m.light->shutter_open();
      if (!on)
        d.state = on.error().message;
      else if (!open)
        d.state = open.error().message;
      else
        d.state =
            fmt::format("ok: lamp {}, shutter {}", *on ? "on" : "off", *open ? "open" : "closed");
    }
    out.push_back(std::move(d));
  }
  return out;
}

Result<SubmitResult> RunEngine::submit(const SubmitRequest& request) {
  return impl_->submit(request);
}

Result<void> RunEngine::pause(PauseMode mode) {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    const EngineState s = m.status.state;
    const bool suspended_only =
        s == EngineState::kPaused && m.status.suspended && !m.operator_paused;
    if (s != EngineState::kRunning && !suspended_only) {
      if (s == EngineState::kPaused)
        return make_error(ErrorCode::kNotReady,
                          "pause: the run is "
                          "paused already");
      return not_ready(s, "pause: only a running run can be paused");
    }
    if (!m.requests.pause || mode == PauseMode::kNow) m.requests.pause = mode;
    if (mode == PauseMode::kNow && s == EngineState::kRunning) {
      m.interrupt = true;
      m.gantry().request_stop();
    }
  }
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::resume() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (m.status.state != EngineState::kPaused || !m.status.run)
      return not_ready(m.status.state, "resume: only a paused run can be resumed");
    m.requests.resume = true;
  }
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::abort(std::optional<std::int64_t> run_id) {
  Impl& m = *impl_;
  std::unique_lock lock(m.mutex);
  const bool current = m.status.run && (!run_id || *run_id == m.status.run->run);
  if (current || (!run_id && m.status.state == EngineState::kCalibrating)) {
    m.requests.abort = true;
    if (m.status.state != EngineState::kFaulted) {
      m.interrupt = true;
      m.gantry().request_stop();
    }
    lock.unlock();
    m.wake.notify_all();
    return {};
  }
  if (!run_id) return not_ready(m.status.state, "abort: no run is current");
  auto queued = std::find_if(m.status.queue.begin(), m.status.queue.end(),
                             [&](const QueuedRun& q) { return q.run == *run_id; });
  if (queued == m.status.queue.end()) {
    lock.unlock();
    std::lock_guard store_lock(m.store_mutex);
    auto info = m.store->run(*run_id);
    if (!info)
      return make_error(ErrorCode::kInvalidArgument, "abort: run {}: no such run", *run_id);
    return make_error(ErrorCode::kNotReady, "abort: run {} is {}: neither current nor queued",
                      *run_id, store::to_string(info->state));
  }
  const QueuedRun q = *queued;
  m.status.queue.erase(queued);
  lock.unlock();
  {
    std::lock_guard store_lock(m.store_mutex);
    GONIO_TRY(m.store->set_run_state(q.run, store::RunState::kAborted));
    (void)m.store->add_event(q.run, std::nullopt, "aborted", "aborted while queued");
  }
  m.publish(run_event(q.run, q.uuid, "aborted", fmt::format("run {} aborted while queued", q.run)));
  m.log(spdlog::level::info, LogLine("run_aborted").add("while", "queued"), q.run, std::nullopt);
  return {};
}

Result<void> RunEngine::emergency_stop() {
  Impl& m = *impl_;
  // At once, from this thread: every axis's fastest stop, then the shutter.
  m.interrupt = true;
  m.gantry().emergency_stop();
  m.close_shutter();
  {
    std::lock_guard lock(m.mutex);
    m.needs_homing = true;
    m.status.homed = false;  // the axes' stops latch until they are homed again
    m.status.fault = "emergency stop";
    m.status.suspended.reset();
    m.set_state_locked(EngineState::kFaulted, "emergency stop");
  }
  Event e;
  e.kind = "fault";
  e.message = "emergency stop: every axis stopped, shutter closed; faulted until reset";
  e.data = {{"reason", "emergency stop"}};
  m.publish(std::move(e));
  m.log(spdlog::level::warn, LogLine("emergency_stop"), std::nullopt, std::nullopt);
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::reset() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (m.status.state != EngineState::kFaulted)
      return not_ready(m.status.state, "reset: only a faulted engine can be reset");
    m.do_reset_locked();
  }
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::continue_(const std::string& request_id) {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (!m.status.waiting)
      return make_error(ErrorCode::kNotReady, "continue {}: nothing waits for the operator",
                        request_id);
    if (m.status.waiting->id != request_id)
      return make_error(ErrorCode::kInvalidArgument, "continue {}: no such request; {} ({}) waits",
                        request_id, m.status.waiting->id, m.status.waiting->what);
    m.requests.continued = request_id;
  }
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::home() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    const EngineState s = m.status.state;
    if (s != EngineState::kIdle && s != EngineState::kPaused)
      return not_ready(s, "home: only an idle or paused engine homes");
    m.jobs.push_back([&m] { m.job_home("homing on request"); });
  }
  m.wake.notify_all();
  return {};
}

Result<kinematics::Joints> RunEngine::move(const MoveRequest& request) {
  Impl& m = *impl_;
  if (request.pair.has_value() == request.joints.has_value())
    return make_error(ErrorCode::kInvalidArgument,
                      "move: give either a direction pair or joints, not {}",
                      request.pair ? "both" : "neither");
  {
    std::lock_guard lock(m.mutex);
    const EngineState s = m.status.state;
    if (s != EngineState::kIdle && s != EngineState::kPaused)
      return not_ready(s, "move: only an idle or paused engine moves on request");
  }
  return m.on_worker<kinematics::Joints>([&m, request] { return m.job_move(request); });
}

Result<CaptureResult> RunEngine::capture(const CaptureRequest& request) {
  Impl& m = *impl_;
  if (!std::isfinite(request.exposure_us) || request.exposure_us <= 0)
    return make_error(ErrorCode::kInvalidArgument, "capture: exposure_us = {}: must be > 0",
                      request.exposure_us);
  {
    std::lock_guard lock(m.mutex);
    const EngineState s = m.status.state;
    if (s != EngineState::kIdle && s != EngineState::kPaused)
      return not_ready(s, "capture: only an idle or paused engine captures on request");
  }
  return m.on_worker<CaptureResult>([&m, request] { return m.job_capture(request); });
}

Result<void> RunEngine::calibrate(const CalibrateRequest& request) {
  Impl& m = *impl_;
  if (request.white_standard) GONIO_TRY(request.white_standard->validate());
  {
    std::lock_guard lock(m.mutex);
    const EngineState s = m.status.state;
    if (s != EngineState::kIdle) return not_ready(s, "calibrate: only an idle engine calibrates");
    if (m.light == nullptr)
      return make_error(ErrorCode::kNotReady, "calibrate: the instrument has no light source");
    m.jobs.push_back([&m, request] { m.job_calibrate(request); });
  }
  m.wake.notify_all();
  return {};
}

Result<void> RunEngine::set_lamp(bool on) {
  Impl& m = *impl_;
  if (m.light == nullptr)
    return make_error(ErrorCode::kNotReady, "lamp: the instrument has no light source");
  GONIO_TRY(m.light->set_lamp(on));
  m.log(spdlog::level::info, LogLine("lamp").add("on", on), std::nullopt, std::nullopt);
  m.wake.notify_all();
  return {};
}

}  // namespace gonio::engine
