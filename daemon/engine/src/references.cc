// A run's reference measurements between its targets (the plan's dark_every and white_every;
// docs/daemon.md, "References"):
//
//   dark   before target 0, before every dark_every-th target, and after the last: at the
//          target's pose and sample ROI (after its move, before its exposures), the shutter
//          closed, two frames at each of two exposure times (the bracket's start and its
//          longest), fitted (calibration::fit_dark_model) and compared with the dark model
//          the run was planned with. The difference of offsets and the fitted dark current
//          replace the model's for the targets from there on (and for the merge and the
//          bracket planner). Stored in the target's own commit, so that a run resumed after
//          a crash measures it again at the same pose, with the same simulator noise.
//   white  before every white_every-th target and after the last (white_every = 0: never):
//          the operator mounts the white standard, the instrument constant is measured as
//          the calibration measured it (acquisition::run_white_reference), the operator
//          mounts the sample again; stored at once (it cost a person's time). The ratio to
//          the calibration's constant is recorded and reported, and a drift beyond 3σ is
//          a warning: the samples keep the calibration's scale (see docs/daemon.md, "Why
//          the white reference is not applied").
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "engine_impl.h"
#include "gonio/acquisition/capture.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/calibration/sensor_calibration.h"

namespace gonio::engine {
namespace {

// The two exposure times of a dark reference: the bracket's first exposure and the longest
// one it may take, at least 4 times apart (the dark current's lever arm).
std::array<double, 2> dark_exposures(const calibration::BracketOptions& b) {
  const double longest = std::min(b.max_exposure_s, b.max_total_exposure_s / 2);
  double t_short = std::clamp(b.start_exposure_s, b.min_exposure_s, b.max_exposure_s);
  double t_long = std::clamp(std::max(longest, 4 * t_short), b.min_exposure_s, b.max_exposure_s);
  if (t_long < 4 * t_short) t_short = std::max(b.min_exposure_s, t_long / 4);
  return {t_short, t_long};
}

// The dark model's mean offset (t = 0) over `roi`, DN: of its offset map there when it has
// one, else its offset.
double model_offset_over(const calibration::DarkModel& m, const Roi& roi) {
  if (m.offset_map.empty()) return m.offset_dn.value;
  double sum = 0;
  std::size_t n = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      if (x < m.roi.x || y < m.roi.y || x >= m.roi.x + m.roi.width || y >= m.roi.y + m.roi.height)
        continue;
      sum += m.offset_map[std::size_t(y - m.roi.y) * std::size_t(m.roi.width) +
                          std::size_t(x - m.roi.x)];
      ++n;
    }
  }
  return n > 0 ? sum / double(n) : m.offset_dn.value;
}

// The planned sensor calibration with a dark reference applied: its offset shifted (the map
// too), its dark current replaced.
Result<calibration::SensorCalibration> with_dark(const calibration::SensorCalibration& planned,
                                                 const store::ReferenceMeasurement& ref) {
  const nlohmann::json j = nlohmann::json::parse(ref.summary, nullptr, false);
  const auto number = [&](const char* key) -> std::optional<double> {
    if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nullopt;
    return j[key].get<double>();
  };
  const auto shift = number("offset_shift_dn"), shift_sigma = number("offset_sigma_dn");
  const auto rate = number("rate_dn_per_s"), rate_sigma = number("rate_sigma_dn_per_s");
  if (!shift || !shift_sigma || !rate || !rate_sigma)
    return make_error(ErrorCode::kInvalidArgument,
                      "dark reference before target {}: its summary lacks offset_shift_dn, "
                      "offset_sigma_dn, rate_dn_per_s or rate_sigma_dn_per_s: {}",
                      ref.before_target, ref.summary);
  calibration::SensorCalibration s = planned;
  calibration::DarkModel& d = s.dark;
  d.offset_dn.value += *shift;
  d.offset_dn.standard_error = *shift_sigma;
  for (float& v : d.offset_map)
    v = static_cast<float>(double(v) + *shift);
  d.rate_dn_per_s.value = *rate;
  d.rate_dn_per_s.standard_error = *rate_sigma;
  d.offset_rate_covariance = 0;
  return s;
}

}  // namespace

Result<void> RunEngine::Impl::ask_to_mount(acquisition::Mount m,
                                           const acquisition::InstrumentCalibrationOptions& o) {
  const auto board = [](const calibration::ChessboardSpec& b) {
    return fmt::format("{} × {} squares of {:g} mm", b.squares_x, b.squares_y, b.square_m * 1e3);
  };
  using acquisition::Mount;
  std::string what, thing;
  switch (m) {
    case Mount::kLargeChessboard:
      what = "mount:large_chessboard";
      thing = fmt::format("the large chessboard ({})", board(o.geometric.large_board));
      break;
    case Mount::kChessboard:
      what = "mount:chessboard";
      thing = fmt::format("the sample-sized chessboard ({})", board(o.geometric.board));
      break;
    case Mount::kMirror:
      what = "mount:mirror";
      thing = "the front-surface mirror";
      break;
    case Mount::kWhiteStandard:
      what = "mount:white_standard";
      thing = "the white reference standard";
      break;
    case Mount::kSample:
      what = "mount:sample";
      thing = "the sample";
      break;
  }
  return wait_for_operator(
      what, fmt::format("mount {} in the sample holder, then `gonioctl continue`", thing));
}

Result<std::optional<store::ReferenceMeasurement>> RunEngine::Impl::dark_reference_before(
    int index) {
  RunContext& r = *run;
  if (!r.dark_due(index) || r.stored_reference("dark", index) != nullptr) return std::nullopt;
  if (light == nullptr)
    return make_error(ErrorCode::kNotReady, "dark reference: no light source to close");
  const std::array<double, 2> t = dark_exposures(r.plan.capture.hdr);
  auto frames = acquisition::capture_dark_series(*camera, *light, t, 2, options.capture);
  if (!frames) return make_error(std::move(frames).error().with_context("dark reference"));
  auto fitted = calibration::fit_dark_model(*frames);
  if (!fitted) return make_error(std::move(fitted).error().with_context("dark reference"));
  const Roi roi = frames->front().frame.meta.roi;
  const calibration::DarkModel& planned = r.planned_sensor.dark;
  const double planned_offset = model_offset_over(planned, roi);
  store::ReferenceMeasurement ref;
  ref.run = r.info.id;
  ref.kind = "dark";
  ref.before_target = index;
  ref.utc = store::utc_now();
  const nlohmann::json summary = {
      {"exposures_s", {t[0], t[1]}},
      {"frames", frames->size()},
      {"roi", {roi.x, roi.y, roi.width, roi.height}},
      {"offset_dn", fitted->offset_dn.value},
      {"offset_sigma_dn", fitted->offset_dn.standard_error},
      {"planned_offset_dn", planned_offset},
      {"offset_shift_dn", fitted->offset_dn.value - planned_offset},
      {"rate_dn_per_s", fitted->rate_dn_per_s.value},
      {"rate_sigma_dn_per_s", fitted->rate_dn_per_s.standard_error},
      {"planned_rate_dn_per_s", planned.rate_dn_per_s.value},
  };
  ref.summary = summary.dump();
  log(spdlog::level::info,
      LogLine("dark_reference")
          .add("before_target", index)
          .add("offset_dn", fitted->offset_dn.value)
          .add("offset_shift_dn", fitted->offset_dn.value - planned_offset)
          .add("rate_dn_per_s", fitted->rate_dn_per_s.value),
      r.info.id, index);
  return ref;
}

Result<void> RunEngine::Impl::use_dark_for(int index, const store::ReferenceMeasurement* fresh) {
  RunContext& r = *run;
  const store::ReferenceMeasurement* ref = fresh;
  if (ref == nullptr) {  // the stored one with the largest before_target up to `index`
    for (const store::ReferenceMeasurement& m : r.references) {
      if (m.kind == "dark" && m.before_target <= index &&
          (ref == nullptr || m.before_target > ref->before_target))
        ref = &m;
    }
  }
  const std::optional<int> wanted =
      ref != nullptr ? std::optional<int>(ref->before_target) : std::nullopt;
  if (wanted == r.dark_applied && fresh == nullptr) return {};
  calibration::SensorCalibration sensor = r.planned_sensor;
  if (ref != nullptr) {
    auto applied = with_dark(r.planned_sensor, *ref);
    if (!applied) return tl::unexpected(std::move(applied.error()));
    sensor = std::move(*applied);
  }
  auto bracket = calibration::BracketPlanner::create(sensor, r.plan.capture.hdr, options.merge);
  if (!bracket) return make_error(std::move(bracket).error().with_context("dark reference"));
  r.bracket.emplace(std::move(*bracket));
  r.calibration.sensor = std::move(sensor);
  r.dark_applied = wanted;
  return {};
}

namespace {

// The certificate a white reference during a run measures against: the one its calibration
// was made with, so that the ratio to the calibration's constant shows the instrument's drift
// and not a change of certificate. An R certificate comes from the calibration's record; a
// certified table (which the record names but does not hold) must be the configured one.
Result<calibration::WhiteCertificate> run_certificate(
    const calibration::RunCalibration& cal, const calibration::WhiteCertificate& configured) {
  if (cal.uncalibrated) return configured;
  const calibration::CalibrationSet::White& w = cal.white;
  if (w.table_file.empty()) {
    calibration::WhiteCertificate c;
    c.reflectance_factor = w.reflectance_factor;
    c.reflectance_factor_sigma = w.reflectance_factor_sigma;
    c.serial = w.serial;
    c.certificate_date = w.certificate_date;
    return c;
  }
  if (!configured.table || configured.table_name() != w.table_file)
    return make_error(ErrorCode::kNotReady,
                      "the calibration measured against the certified table {}, and the "
                      "configuration names {}: configure that table in "
                      "[daemon.calibration.white_standard], or calibrate again",
                      w.table_file,
                      configured.table ? configured.table_name() : std::string("none"));
  return configured;
}

}  // namespace

Result<void> RunEngine::Impl::white_reference_before(int index) {
  RunContext& r = *run;
  if (!r.white_due(index) || r.stored_reference("white", index) != nullptr) return {};
  if (light == nullptr) return make_error(ErrorCode::kNotReady, "white reference: no light source");
  const acquisition::InstrumentCalibrationOptions& procedure = options.calibration_procedure;
  acquisition::InstrumentDevices devices{gantry(), *light, *camera};
  const acquisition::MountRequest mount = [&](acquisition::Mount m) {
    return ask_to_mount(m, procedure);
  };
  auto certificate = run_certificate(r.calibration, procedure.white.certificate);
  if (!certificate)
    return make_error(std::move(certificate).error().with_context("white reference"));
  acquisition::WhiteProcedureOptions white = procedure.white;
  white.certificate = std::move(*certificate);
  auto measured = acquisition::run_white_reference(
      devices, mount, r.calibration.calibration.geometry, r.calibration.sensor, white,
      options.capture, [this](std::string_view line) {
        log(spdlog::level::info, LogLine("white_reference_step").add("line", line), run->info.id,
            std::nullopt);
      });
  if (!measured) return make_error(std::move(measured).error().with_context("white reference"));
  GONIO_TRY(ask_to_mount(acquisition::Mount::kSample, procedure));
  const calibration::WhiteReference& w = measured->reference;
  const double planned = r.calibration.calibration.instrument_constant;
  const double planned_sigma = r.calibration.calibration.instrument_constant_sigma;
  nlohmann::json summary = {{"constant", w.constant},
                            {"constant_sigma", w.constant_sigma},
                            {"pixels", w.pixels},
                            {"frames", w.frames},
                            {"white_standard", white.certificate.describe()}};
  std::optional<double> ratio, ratio_sigma;
  if (!r.calibration.calibration.relative && planned > 0) {
    ratio = w.constant / planned;
    ratio_sigma = *ratio * std::hypot(w.constant_sigma / w.constant, planned_sigma / planned);
    summary["planned_constant"] = planned;
    summary["planned_constant_sigma"] = planned_sigma;
    summary["ratio"] = *ratio;
    summary["ratio_sigma"] = *ratio_sigma;
  }
  nlohmann::json joints = nlohmann::json::array();
  for (const kinematics::Joints& j : measured->joints)
    joints.push_back({j.light_deg, j.detector_deg, j.tilt_deg, j.azimuth_deg});
  summary["joints"] = std::move(joints);
  store::ReferenceMeasurement ref;
  ref.run = r.info.id;
  ref.kind = "white";
  ref.before_target = index;
  ref.utc = store::utc_now();
  ref.summary = summary.dump();
  {
    std::lock_guard store_lock(store_mutex);
    GONIO_TRY(store->add_reference(ref));
  }
  reference_stored(ref);
  const bool drifted = ratio && *ratio_sigma > 0 && std::abs(*ratio - 1) > 3 * *ratio_sigma;
  Event e;
  e.kind = "reference";
  e.run = r.info.id;
  e.message = ratio ? fmt::format(
                          "white reference before target {}: the instrument constant is {:.4f} "
                          "± {:.4f} of the calibration's{}",
                          index, *ratio, *ratio_sigma,
                          drifted ? ": more than 3σ off, recalibrate before the next run" : "")
                    : fmt::format(
                          "white reference before target {}: constant {:.6g} ± {:.2g} (an "
                          "uncalibrated run: no calibration to compare with)",
                          index, w.constant, w.constant_sigma);
  e.data = nlohmann::json::parse(ref.summary);
  e.data["kind"] = "white";
  e.data["before_target"] = index;
  e.data["drifted"] = drifted;
  publish(std::move(e));
  log(drifted ? spdlog::level::warn : spdlog::level::info,
      LogLine("white_reference")
          .add("before_target", index)
          .add("constant", w.constant)
          .add("ratio", ratio.value_or(std::nan("")))
          .add("drifted", drifted),
      r.info.id, std::nullopt);
  return {};
}

void RunEngine::Impl::reference_stored(const store::ReferenceMeasurement& ref) {
  run->references.push_back(ref);
  if (ref.kind != "dark") return;  // the white reference publishes its own, with the ratio
  Event e;
  e.kind = "reference";
  e.run = ref.run;
  e.data = nlohmann::json::parse(ref.summary, nullptr, false);
  if (!e.data.is_object()) e.data = nlohmann::json::object();
  e.data["kind"] = "dark";
  e.data["before_target"] = ref.before_target;
  e.message = fmt::format(
      "dark reference before target {}: offset {:.3f} DN ({:+.3f} DN from "
      "the dark model), dark current {:.3g} DN/s",
      ref.before_target, e.data.value("offset_dn", 0.0), e.data.value("offset_shift_dn", 0.0),
      e.data.value("rate_dn_per_s", 0.0));
  publish(std::move(e));
}

Result<bool> RunEngine::Impl::end_references() {
  RunContext& r = *run;
  const int end = static_cast<int>(r.targets.size());
  if (auto w = white_reference_before(end); !w) {
    if (interrupt) return false;
    return tl::unexpected(std::move(w.error()));
  }
  auto dark = dark_reference_before(end);
  if (!dark) {
    if (interrupt) return false;
    return tl::unexpected(std::move(dark.error()));
  }
  if (*dark) {
    {
      std::lock_guard store_lock(store_mutex);
      GONIO_TRY(store->add_reference(**dark));
    }
    reference_stored(**dark);
  }
  return true;
}

}  // namespace gonio::engine
