// Work outside a run, done on the worker: homing, a move, a single frame, the calibration
// procedure with its operator waits (docs/daemon.md, "Operator waits").
#include <algorithm>
#include <cmath>
#include <limits>

#include "engine_impl.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/common/png.h"
#include "gonio/store/records.h"

namespace gonio::engine {

void RunEngine::Impl::job_home(const std::string& why) {
  if (stopping) return;
  auto homed = home_gantry(why);
  if (!homed && !interrupt) fault("homing failed: " + homed.error().message);
}

Result<kinematics::Joints> RunEngine::Impl::job_move(const MoveRequest& request) {
  {
    std::lock_guard lock(mutex);
    if (stopping) return make_error(ErrorCode::kStopped, "move: the daemon is stopping");
    const EngineState s = status.state;
    if (s != EngineState::kIdle && s != EngineState::kPaused)
      return make_error(ErrorCode::kNotReady, "move: the engine is {}", to_string(s));
  }
  if (needs_homing)
    return make_error(ErrorCode::kNotReady,
                      "move: the gantry must be homed first (after an "
                      "emergency stop or a fault)");
  // A pair outside a run is taken in the stage's frame (no sample rotation).
  auto moved = request.pair ? gantry().move_to(*request.pair) : gantry().move_to(*request.joints);
  if (!moved) return make_error(std::move(moved).error().with_context("move"));
  const kinematics::Joints& j = moved->final_position;
  log(spdlog::level::info,
      LogLine("moved")
          .add("light_deg", j.light_deg)
          .add("detector_deg", j.detector_deg)
          .add("tilt_deg", j.tilt_deg)
          .add("azimuth_deg", j.azimuth_deg)
          .add("duration_s", moved->duration_s),
      std::nullopt, std::nullopt);
  return j;
}

Result<CaptureResult> RunEngine::Impl::job_capture(const CaptureRequest& request) {
  {
    std::lock_guard lock(mutex);
    if (stopping) return make_error(ErrorCode::kStopped, "capture: the daemon is stopping");
    const EngineState s = status.state;
    if (s != EngineState::kIdle && s != EngineState::kPaused)
      return make_error(ErrorCode::kNotReady, "capture: the engine is {}", to_string(s));
  }
  GONIO_TRY(camera->set_roi(full_sensor));
  if (light != nullptr) GONIO_TRY(light->set_shutter(!request.dark));
  auto e = acquisition::capture_one(*camera, monitor(), request.exposure_us * 1e-6, request.dark,
                                    options.capture);
  close_shutter();  // closed outside runs
  if (!e) return make_error(std::move(e).error().with_context("capture"));
  const Frame& f = e->frame;
  CaptureResult out;
  out.exposure_us = f.meta.exposure_us;
  out.monitor_a = e->monitor_a;
  out.width = f.meta.roi.width;
  out.height = f.meta.roi.height;
  out.utc = store::utc_now();
  double top = std::ldexp(1.0, gonio::significant_bits(f.meta.format)) - 1;
  {
    std::lock_guard lock(mutex);
    if (calibration && !calibration->uncalibrated && calibration->sensor.format == f.meta.format)
      top = std::min(top, calibration->sensor.saturation_dn.value);
  }
  if (!f.pixels.empty()) {
    const auto [lo, hi] = std::minmax_element(f.pixels.begin(), f.pixels.end());
    out.min_dn = *lo;
    out.max_dn = *hi;
    double sum = 0;
    for (const std::uint16_t v : f.pixels) {
      sum += v;
      out.saturated += v >= top;
    }
    out.mean_dn = sum / double(f.pixels.size());
  }
  // The frame as a 16-bit grey PNG, values as the camera gave them.
  PngImage image;
  image.width = out.width;
  image.height = out.height;
  image.bit_depth = 16;
  image.row = [&](int y) {
    return static_cast<const void*>(f.pixels.data() + static_cast<std::size_t>(y) *
                                                          static_cast<std::size_t>(out.width));
  };
  auto png = encode_png(image);
  if (!png)
    return make_error(ErrorCode::kInternal, "capture: encoding the {} × {} frame as PNG failed: {}",
                      out.width, out.height, png.error().message);
  out.png.assign(png->begin(), png->end());
  log(spdlog::level::info,
      LogLine("captured")
          .add("exposure_us", out.exposure_us)
          .add("dark", request.dark)
          .add("mean_dn", out.mean_dn)
          .add("saturated", out.saturated),
      std::nullopt, std::nullopt);
  return out;
}

Result<void> RunEngine::Impl::wait_for_operator(const std::string& what,
                                                const std::string& message) {
  std::unique_lock lock(mutex);
  OperatorRequest req{fmt::format("op-{}", next_request_id++), what, message, store::utc_now()};
  const std::optional<std::int64_t> run_id =
      status.run ? std::optional<std::int64_t>(status.run->run) : std::nullopt;
  status.waiting = req;
  requests.continued.reset();
  {
    Event e;
    e.kind = "operator";
    e.run = run_id;
    e.message = message;
    e.data = {{"id", req.id}, {"what", what}, {"message", message}};
    publish(std::move(e));
  }
  log(spdlog::level::info, LogLine("operator_wait").add("id", req.id).add("what", what), run_id,
      std::nullopt);
  wake.wait(lock, [&] {
    return requests.continued == req.id || requests.abort || stopping ||
           status.state == EngineState::kFaulted;
  });
  status.waiting.reset();
  Event e;
  e.kind = "operator";
  e.run = run_id;
  if (requests.continued == req.id) {
    requests.continued.reset();
    e.message = fmt::format("{} done", req.id);
    e.data = {{"id", req.id}, {"done", true}};
    publish(std::move(e));
    log(spdlog::level::info, LogLine("operator_done").add("id", req.id), run_id, std::nullopt);
    return {};
  }
  const std::string why = stopping                                ? "the daemon is stopping"
                          : status.state == EngineState::kFaulted ? "emergency stop or fault"
                                                                  : "aborted";
  e.message = fmt::format("{} cancelled: {}", req.id, why);
  e.data = {{"id", req.id}, {"done", false}, {"reason", why}};
  publish(std::move(e));
  return make_error(ErrorCode::kStopped, "operator request {} ({}): {}", req.id, what, why);
}

void RunEngine::Impl::job_calibrate(const CalibrateRequest& request) {
  if (stopping) return;
  set_state(EngineState::kCalibrating, "calibration on request");
  acquisition::InstrumentCalibrationOptions o = options.calibration_procedure;
  o.instrument_name =
      request.instrument_name.empty() ? options.instrument_name : request.instrument_name;
  o.instrument_config_hash = options.instrument_config_hash;
  if (request.white_standard) o.white.certificate = *request.white_standard;
  o.capture = options.capture;
  o.log = [this](std::string_view line) {
    log(spdlog::level::info, LogLine("calibration_step").add("line", line), std::nullopt,
        std::nullopt);
  };
  log(spdlog::level::info,
      LogLine("calibration_start")
          .add("white_standard", o.white.certificate.describe())
          .add("from", request.white_standard ? "request" : "configuration"),
      std::nullopt, std::nullopt);
  const auto t0 = std::chrono::steady_clock::now();
  auto run_procedure = [&]() -> Result<calibration::CalibrationSet> {
    bool homed = !needs_homing;
    for (std::size_t i = 0; i < kinematics::kJointCount && homed; ++i)
      homed = gantry().axis(i).homed();
    if (!homed) GONIO_TRY(home_gantry("homing before the calibration"));
    set_state(EngineState::kCalibrating, "calibration on request");
    // The procedure needs the lamp on and the shutter open (procedure.h).
    GONIO_TRY(light->set_lamp(true));
    GONIO_TRY(light->set_shutter(true));
    acquisition::InstrumentDevices devices{gantry(), *light, *camera};
    const acquisition::MountRequest mount = [this, &o](acquisition::Mount m) {
      return ask_to_mount(m, o);
    };
    return acquisition::calibrate_instrument(devices, mount, o);
  };
  auto set = run_procedure();
  close_shutter();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Result<void> saved;
  if (set) {
    saved = set->save(calibration_path);
    if (saved) saved = load_calibration();
  }
  if (!set || !saved) {
    const std::string error = !set ? set.error().message : saved.error().message;
    log(spdlog::level::err, LogLine("calibration_failed").add("error", error).add("wall_s", wall_s),
        std::nullopt, std::nullopt);
  } else {
    log(spdlog::level::info,
        LogLine("calibrated")
            .add("id", set->id)
            .add("path", calibration_path)
            .add("wall_s", wall_s),
        std::nullopt, std::nullopt);
  }
  std::lock_guard lock(mutex);
  requests.abort = false;
  consume_interrupt_locked();
  if (status.state == EngineState::kCalibrating)
    set_state_locked(EngineState::kIdle,
                     set && saved ? "calibration saved" : "calibration failed or aborted");
}

}  // namespace gonio::engine
