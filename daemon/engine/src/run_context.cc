// Building a run's context from the store's record of it: the plan parsed again from its
// stored text (for its capture settings; the targets are the store's), the
// calibration the run was planned with (stored with the run; none: an uncalibrated run with
// the camera's nominal sensor), the pipeline and bracket planner, and the planner's estimate
// of each target for the ETA. The camera is set to the pixel format, gain and black level the
// sensor calibration was measured at, since the merge refuses frames of other settings.
#include <cmath>
#include <filesystem>

#include "engine_impl.h"
#include "gonio/plan/planner.h"

namespace gonio::engine {

int RunContext::done() const {
  int n = 0;
  for (const store::TargetInfo& t : targets)
    n += t.state == store::TargetState::kDone;
  return n;
}

int RunContext::failed() const {
  int n = 0;
  for (const store::TargetInfo& t : targets)
    n += t.state == store::TargetState::kFailed;
  return n;
}

std::optional<int> RunContext::next_target() const {
  for (const store::TargetInfo& t : targets) {
    if (t.state == store::TargetState::kPending) return t.index;
    if (t.state == store::TargetState::kFailed && t.attempts < max_attempts) return t.index;
  }
  return std::nullopt;
}

double RunContext::eta_s() const {
  double remaining = 0;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const store::TargetInfo& t = targets[i];
    const bool left = t.state == store::TargetState::kPending ||
                      (t.state == store::TargetState::kFailed && t.attempts < max_attempts);
    if (left && i < planned_s.size()) remaining += planned_s[i];
  }
  const double pace = planned_done_s > 0 ? wall_done_s / planned_done_s : default_pace;
  return remaining * pace;
}

bool RunContext::dark_due(int index) const {
  const int every = plan.capture.dark_every;
  return index == 0 || index == static_cast<int>(targets.size()) ||
         (every > 0 && index % every == 0);
}

bool RunContext::white_due(int index) const {
  const int every = plan.capture.white_every;
  return every > 0 && index > 0 &&
         (index % every == 0 || index == static_cast<int>(targets.size()));
}

const store::ReferenceMeasurement* RunContext::stored_reference(std::string_view kind,
                                                                int before) const {
  for (const store::ReferenceMeasurement& r : references)
    if (r.kind == kind && r.before_target == before) return &r;
  return nullptr;
}

Result<std::unique_ptr<RunContext>> RunEngine::Impl::make_run_context(const store::RunInfo& info) {
  auto ctx = std::make_unique<RunContext>();
  ctx->info = info;
  const std::string what = fmt::format("run {}", info.id);

  auto plan = plan::parse_plan_string(info.plan, what + " plan");
  if (!plan) return make_error(std::move(plan).error().with_context(what));
  // The targets are the store's, so a list plan's file is not read again (its copy stays in
  // the folder the store's `plan_files` event names, for the record).
  ctx->plan = std::move(*plan);
  ctx->repeats = ctx->plan.capture.repeats;
  ctx->max_attempts = options.target_attempts;

  auto targets = store->targets(info.id);
  if (!targets) return make_error(std::move(targets).error());
  ctx->targets = std::move(*targets);
  if (ctx->targets.empty()) return make_error(ErrorCode::kInvalidArgument, "{}: no targets", what);

  // The calibration the run was planned with.
  calibration::RunCalibration& cal = ctx->calibration;
  if (info.calibration_id.empty()) {
    cal.calibration.relative = true;
    cal.calibration.instrument_constant = 1;
    cal.calibration.id = "uncalibrated";
    cal.id = "uncalibrated";
    cal.uncalibrated = true;
    cal.note = "submitted with allow_uncalibrated and no calibration loaded";
    auto format = camera->pixel_format();
    if (!format) return make_error(std::move(format).error().with_context(what));
    auto gain = camera->gain_db();
    auto black = camera->black_level();
    const NominalSensor datasheet =
        options.instrument.camera ? options.instrument.camera->datasheet : NominalSensor{};
    auto sensor =
        nominal_sensor_calibration(datasheet, *format, gain ? *gain : 0.0, black ? *black : 0.0);
    if (!sensor) return make_error(std::move(sensor).error().with_context(what));
    cal.sensor = std::move(*sensor);
  } else {
    auto json = store->calibration(info.calibration_id);
    if (!json) return make_error(std::move(json).error().with_context(what));
    const nlohmann::json j = nlohmann::json::parse(*json, nullptr, false);
    if (j.is_discarded())
      return make_error(ErrorCode::kInvalidArgument, "{}: calibration {}: stored JSON unreadable",
                        what, info.calibration_id);
    auto set = calibration::CalibrationSet::from_json(
        j, fmt::format("calibration {} (stored with {})", info.calibration_id, what),
        std::filesystem::path(calibration_path).parent_path().string());
    if (!set) return make_error(std::move(set).error());
    cal.calibration = set->to_pipeline();
    cal.sensor = set->sensor();
    cal.id = set->id;
    cal.white_standard = set->white.describe_certificate();
    cal.white = set->white;
    const calibration::SensorCalibration& s = cal.sensor;
    GONIO_TRY(camera->set_pixel_format(s.format));
    if (std::isfinite(s.gain_db)) GONIO_TRY(camera->set_gain_db(s.gain_db));
    if (std::isfinite(s.black_level)) GONIO_TRY(camera->set_black_level(s.black_level));
  }
  auto pipeline = calibration::Pipeline::create(cal.calibration, options.pipeline);
  if (!pipeline) return make_error(std::move(pipeline).error().with_context(what));
  ctx->pipeline.emplace(std::move(*pipeline));
  ctx->roi_pipeline.emplace(*ctx->pipeline);
  // The camera's region rules in the run's pixel format (steps may depend on it), and a
  // calibration made for this sensor: refused here once, not at every target.
  auto limits = camera->roi_limits();
  if (!limits)
    return make_error(std::move(limits).error().with_context(what + ": the camera's ROI rules"));
  const calibration::CameraIntrinsics& in = cal.calibration.geometry.intrinsics;
  if (in.width_px != limits->x.extent || in.height_px != limits->y.extent)
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: the calibration's camera is {}×{} pixels, the camera's sensor {}×{}",
                      what, in.width_px, in.height_px, limits->x.extent, limits->y.extent);
  ctx->roi_limits = *limits;
  auto bracket =
      calibration::BracketPlanner::create(cal.sensor, ctx->plan.capture.hdr, options.merge);
  if (!bracket) return make_error(std::move(bracket).error().with_context(what));
  ctx->bracket.emplace(std::move(*bracket));
  ctx->planned_sensor = cal.sensor;
  auto references = store->references(info.id);
  if (!references) return make_error(std::move(references).error().with_context(what));
  ctx->references = std::move(*references);

  // The planner's estimate of each target, for the ETA: the same move model and start pose
  // as at submit, so the same numbers.
  auto planner = plan::Planner::create(options.instrument, ctx->plan);
  if (!planner) return make_error(std::move(planner).error().with_context(what));
  kinematics::Joints prev = planner->options().start;
  for (const store::TargetInfo& t : ctx->targets) {
    const kinematics::Joints j{t.spec.joints.light_deg, t.spec.joints.detector_deg,
                               t.spec.joints.tilt_deg, t.spec.joints.azimuth_deg};
    auto mt = planner->model().move(prev, j);
    ctx->planned_s.push_back((mt ? mt->duration_s : 0.0) + planner->options().capture_s);
    prev = j;
  }
  ctx->default_pace = 1.0 / options.instrument.time_scale.factor();
  return ctx;
}

}  // namespace gonio::engine
