// The calibration procedures over the instrument's devices (procedure.h).
#include "gonio/acquisition/procedure.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>

#include "gonio/drivers/light_source.h"
#include "gonio/motion/gantry.h"

namespace gonio::acquisition {

// The procedures are written in the calibration's terms.
using namespace gonio::calibration;  // NOLINT(google-build-using-namespace)

namespace {

using Clock = std::chrono::steady_clock;

// Wall time and the instrument's own time (the gantry's moves, the exposures) of a step.
struct StepTimes {
  Clock::time_point start = Clock::now();
  double moves_s = 0;
  double exposures_s = 0;
  int frames = 0;

  std::string describe() const {
    const double wall = std::chrono::duration<double>(Clock::now() - start).count();
    return fmt::format("{:.1f} s (instrument: moves {:.1f} s, exposures {:.2f} s)", wall, moves_s,
                       exposures_s);
  }
  void add(const Exposure& e) {
    exposures_s += e.exposure_s();
    ++frames;
  }
};

void emit(const ProcedureLog& log, const std::string& line) {
  if (log) log(line);
}

std::string pose_text(const Joints& j) {
  return fmt::format("α_L = {:g}°, α_D = {:g}°, τ = {:g}°, ψ = {:g}°", j.light_deg, j.detector_deg,
                     j.tilt_deg, j.azimuth_deg);
}

// The devices' settings at the start of a step, put back on every exit path.
struct DeviceState {
  bool shutter_open = false;
  double power_percent = 100;
  Roi roi;
  double exposure_us = 0;

  static Result<DeviceState> read(InstrumentDevices& d) {
    DeviceState s;
    auto shutter = d.light.shutter_open();
    if (!shutter) return make_error(std::move(shutter).error());
    auto power = d.light.power_percent();
    if (!power) return make_error(std::move(power).error());
    auto roi = d.camera.roi();
    if (!roi) return make_error(std::move(roi).error());
    auto exposure = d.camera.exposure_us();
    if (!exposure) return make_error(std::move(exposure).error());
    s.shutter_open = *shutter;
    s.power_percent = *power;
    s.roi = *roi;
    s.exposure_us = *exposure;
    return s;
  }
  // Everything is attempted; the first failure is returned.
  Result<void> restore(InstrumentDevices& d) const {
    Result<void> first;
    const auto keep = [&](Result<void> r, std::string_view what) {
      if (!r && first) first = make_error(std::move(r).error().with_context(what));
    };
    keep(d.light.set_shutter(shutter_open), "restoring the shutter");
    keep(d.light.set_power_percent(power_percent), "restoring the lamp power");
    keep(d.camera.set_roi(roi), "restoring the camera ROI");
    keep(d.camera.set_exposure_us(exposure_us), "restoring the exposure");
    return first;
  }
};

// Runs `body` between reading and restoring the devices' state; `step` prefixes errors.
template <typename T, typename Body>
Result<T> guarded(InstrumentDevices& d, std::string_view step, Body&& body) {
  auto state = DeviceState::read(d);
  if (!state) {
    return make_error(
        std::move(state).error().with_context(fmt::format("{}: reading the devices' state", step)));
  }
  Result<T> result = body();
  auto restored = state->restore(d);
  if (!result) return make_error(std::move(result).error().with_context(step));
  if (!restored) {
    return make_error(std::move(restored).error().with_context(step));
  }
  return result;
}

Result<Joints> move(InstrumentDevices& d, const Joints& target, StepTimes& times) {
  auto m = d.gantry.move_to(target);
  if (!m) return make_error(std::move(m).error());
  times.moves_s += m->duration_s;
  return m->final_position;
}

// A format's DN per Mono12 DN.
double format_scale(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return 1.0 / 16;
    case PixelFormat::kMono16:
      return 16;
    case PixelFormat::kMono12:
      break;
  }
  return 1;
}

double black_of(const Frame& f) {
  const double b = f.meta.black_level;
  return std::isfinite(b) ? b * format_scale(f.meta.format) : 0;
}

// The q-quantile of the frame's pixels above black, as a fraction of the full well.
double bright_level(const Frame& f, double quantile, double full_well_dn) {
  if (f.pixels.empty()) return 0;
  std::vector<std::uint16_t> v(f.pixels);
  const std::size_t k =
      std::min(v.size() - 1, std::size_t(std::floor(quantile * double(v.size() - 1))));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return (double(v[k]) - black_of(f)) / (full_well_dn * format_scale(f.meta.format));
}

double mean_level(const Frame& f) {
  double sum = 0;
  for (const std::uint16_t p : f.pixels)
    sum += p;
  return f.pixels.empty() ? 0 : sum / double(f.pixels.size()) - black_of(f);
}

// A frame whose bright level is within [low, high] of the well, from a pilot at *last_s
// (updated to the exposure that was accepted).
Result<Exposure> auto_exposed(InstrumentDevices& d, const AutoExposureOptions& o, double* last_s,
                              const CaptureOptions& capture, StepTimes& times) {
  double t = std::clamp(*last_s > 0 ? *last_s : o.initial_s, o.min_s, o.max_s);
  double level = 0;
  for (int k = 0; k < o.max_frames; ++k) {
    auto e = capture_one(d.camera, monitor_of(d.light), t, false, capture);
    if (!e) return make_error(std::move(e).error().with_context(fmt::format("frame {}", k)));
    times.add(*e);
    level = bright_level(e->frame, o.quantile, o.full_well_dn);
    if (level >= o.low && level <= o.high) {
      *last_s = t;
      return std::move(*e);
    }
    // Near the top the level says nothing about how far beyond it the light is.
    const double factor = level > 0.95 ? 0.25 : level > 0 ? o.fill / level : 4.0;
    const double next = std::clamp(t * std::clamp(factor, 0.25, 4.0), o.min_s, o.max_s);
    if (next == t) break;
    t = next;
  }
  return make_error(ErrorCode::kOutOfRange,
                    "no exposure within {} … {} s brings the bright level ({:.3f} of the well "
                    "at {:.6g} s) into {} … {}",
                    o.min_s, o.max_s, level, t, o.low, o.high);
}

// The region rules of the camera, with what was being done when they cannot be read.
Result<RoiLimits> camera_roi_limits(drivers::Camera& camera, std::string_view what) {
  auto limits = camera.roi_limits();
  if (!limits) return make_error(std::move(limits).error().with_context(std::string(what)));
  return limits;
}

// The camera's ROI holding [u0, u1) × [v0, v1) and `margin` pixels around.
Roi roi_around(const RoiLimits& limits, double u0, double v0, double u1, double v1, int margin) {
  return limits.enclosing(u0 - margin, v0 - margin, u1 + margin, v1 + margin);
}

// Where the chain puts the board's pattern and `border` squares around it, in pixels; false
// when a corner is behind the camera.
bool board_box(const GantryParameters& chain, const CameraIntrinsics& camera, const Joints& j,
               const ChessboardSpec& spec, double border, double box[4]) {
  const GantryPose g = gantry_pose(chain, j);
  const double hx = (0.5 * spec.squares_x + border) * spec.square_m;
  const double hy = (0.5 * spec.squares_y + border) * spec.square_m;
  box[0] = box[1] = 1e300;
  box[2] = box[3] = -1e300;
  for (const double x : {-hx, hx}) {
    for (const double y : {-hy, hy}) {
      const Vec3d p = g.camera_to_lab.transposed() *
                     (g.sample_origin + g.sample_to_lab * Vec3d{x, y, 0} - g.camera);
      if (!(p.z > 0)) return false;
      const double xc[3] = {p.x, p.y, p.z};
      double u = 0, v = 0;
      camera.project(xc, u, v);
      box[0] = std::min(box[0], u), box[1] = std::min(box[1], v);
      box[2] = std::max(box[2], u), box[3] = std::max(box[3], v);
    }
  }
  return true;
}

// The board at each pose: moved to, framed where the chain expects it, exposed, detected.
Result<std::vector<GantryObservation>> capture_board(
    InstrumentDevices& d, const std::vector<Joints>& poses, const ChessboardSpec& spec,
    const GeometricProcedureOptions& o, const CaptureOptions& capture, std::string_view what,
    StepTimes& times, int* out_of_frame) {
  const GantryParameters& chain = o.gantry.initial;
  const CameraIntrinsics& camera = o.intrinsics.initial;
  auto limits = camera_roi_limits(d.camera, what);
  if (!limits) return make_error(std::move(limits).error());
  std::vector<GantryObservation> out;
  double exposure_s = o.board_exposure.initial_s;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Joints& target = poses[k];
    const std::string label =
        fmt::format("{} pose {} of {} ({})", what, k + 1, poses.size(), pose_text(target));
    double box[4];
    if (!board_box(chain, camera, target, spec, 1.0, box)) {
      return make_error(ErrorCode::kInvalidArgument, "{}: the board is behind the camera", label);
    }
    // Only views whose pattern (and half a square around it) the chain puts inside the frame,
    // half the ROI margin in: detection needs every corner.
    double inner[4];
    board_box(chain, camera, target, spec, 0.5, inner);
    const int margin = o.roi_margin_px / 2;
    if (inner[0] < margin || inner[1] < margin || inner[2] > camera.width_px - margin ||
        inner[3] > camera.height_px - margin) {
      ++*out_of_frame;
      continue;
    }
    auto joints = move(d, target, times);
    if (!joints) return make_error(std::move(joints).error().with_context(label + ": moving"));
    const Roi roi = roi_around(*limits, box[0], box[1], box[2], box[3], o.roi_margin_px);
    if (auto ok = d.camera.set_roi(roi); !ok) {
      return make_error(std::move(ok).error().with_context(label + ": ROI"));
    }
    auto e = auto_exposed(d, o.board_exposure, &exposure_s, capture, times);
    if (!e) return make_error(std::move(e).error().with_context(label));
    auto view = detect_chessboard(e->frame, spec, label);
    if (!view) return make_error(std::move(view).error());
    out.push_back({*joints, std::move(*view)});
  }
  return out;
}

Result<std::vector<MirrorObservation>> capture_mirror(InstrumentDevices& d,
                                                      const GeometricProcedureOptions& o,
                                                      const CaptureOptions& capture,
                                                      StepTimes& times, int* skipped) {
  const std::vector<Joints> poses =
      mirror_scan_poses(o.mirror_detector_deg, o.mirror_half_span_deg, o.mirror_step_deg);
  const CameraIntrinsics& camera = o.intrinsics.initial;
  auto limits = camera_roi_limits(d.camera, "mirror scan");
  if (!limits) return make_error(std::move(limits).error());
  GONIO_TRY(d.light.set_power_percent(o.mirror_lamp_percent));
  std::vector<MirrorObservation> out;
  double exposure_s = o.mirror_exposure.initial_s;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Joints& target = poses[k];
    const std::string label =
        fmt::format("mirror pose {} of {} ({})", k + 1, poses.size(), pose_text(target));
    double u = 0, v = 0;
    if (!predict_highlight(o.gantry.initial, camera, target, kMirrorScanMaxOffsetM, u, v)) continue;
    auto joints = move(d, target, times);
    if (!joints) return make_error(std::move(joints).error().with_context(label + ": moving"));
    const int h = o.mirror_roi_half_px;
    const Roi roi = roi_around(*limits, u - h, v - h, u + h, v + h, 0);
    if (auto ok = d.camera.set_roi(roi); !ok) {
      return make_error(std::move(ok).error().with_context(label + ": ROI"));
    }
    auto e = auto_exposed(d, o.mirror_exposure, &exposure_s, capture, times);
    if (!e) {
      // No highlight where the chain expects it (or one that cannot be exposed): as on the
      // instrument, the frame is left out; the fit says whether enough remain.
      ++*skipped;
      continue;
    }
    auto spot = find_highlight(e->frame, label, o.highlight);
    if (!spot) {
      ++*skipped;
      continue;
    }
    out.push_back({*joints, spot->u, spot->v, label});
  }
  return out;
}

}  // namespace

std::string_view to_string(Mount mount) {
  switch (mount) {
    case Mount::kLargeChessboard:
      return "the large chessboard";
    case Mount::kChessboard:
      return "the chessboard";
    case Mount::kMirror:
      return "the mirror";
    case Mount::kWhiteStandard:
      return "the white standard";
    case Mount::kSample:
      return "the sample";
  }
  return "?";
}

Result<Roi> sample_roi(Pipeline& pipeline, const Joints& joints, const RoiLimits& limits,
                       int margin_px) {
  const CameraIntrinsics& c = pipeline.calibration().geometry.intrinsics;
  const int width = c.width_px, height = c.height_px;
  if (width != limits.x.extent || height != limits.y.extent)
    return make_error(ErrorCode::kInvalidArgument,
                      "the calibration's camera is {}×{} pixels, the camera's sensor {}×{}", width,
                      height, limits.x.extent, limits.y.extent);
  auto mask = pipeline.sample_mask({0, 0, width, height}, joints);
  if (!mask) return make_error(std::move(mask).error());
  int u0 = width, v0 = height, u1 = -1, v1 = -1;
  for (int v = 0; v < height; ++v) {
    const std::uint8_t* row = mask->data() + std::size_t(v) * std::size_t(width);
    for (int u = 0; u < width; ++u) {
      if (row[u] == 0) continue;
      u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
    }
  }
  if (u1 < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "the calibrated geometry puts no usable pixel on the sample at {}",
                      pose_text(joints));
  }
  return roi_around(limits, u0, v0, u1 + 1, v1 + 1, margin_px);
}

std::vector<Joints> GeometricProcedureOptions::default_intrinsics_poses() {
  // board_poses(55, 70) with the stage at the four quarter turns (± a few degrees), so that
  // the board's edges run both ways across the frame (docs/calibration.md, step 1).
  static constexpr double kAzimuths[] = {0, 90, 180, 270, 8, 97, 188, 263};
  std::vector<Joints> out = calibration::board_poses(55, 70);
  for (std::size_t k = 0; k < out.size(); ++k)
    out[k].azimuth_deg = kAzimuths[k % std::size(kAzimuths)];
  return out;
}

Result<void> GeometricProcedureOptions::validate() const {
  GONIO_TRY(board.validate());
  if (!intrinsics_poses.empty()) GONIO_TRY(large_board.validate());
  if (board_poses.size() < 6) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometric calibration: board_poses has {} poses, at least 6 are needed",
                      board_poses.size());
  }
  if (mirror_detector_deg.empty() || !(mirror_step_deg > 0) || !(mirror_half_span_deg > 0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometric calibration: mirror scan of {} camera angles, ±{}° in {}° "
                      "steps: need at least one angle and positive span and step",
                      mirror_detector_deg.size(), mirror_half_span_deg, mirror_step_deg);
  }
  if (!(mirror_lamp_percent > 0 && mirror_lamp_percent <= 100)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometric calibration: mirror_lamp_percent = {} not in (0, 100]",
                      mirror_lamp_percent);
  }
  if (mirror_roi_half_px < 16 || roi_margin_px < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometric calibration: mirror_roi_half_px = {} (>= 16), roi_margin_px = "
                      "{} (>= 0)",
                      mirror_roi_half_px, roi_margin_px);
  }
  GONIO_TRY(intrinsics.validate());
  GONIO_TRY(gantry.validate());
  return {};
}

Result<void> SensorProcedureOptions::validate() const {
  if (dark_exposures_s.size() < 2 || dark_frames_each < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "sensor calibration: {} dark exposure times × {} frames; the dark model "
                      "needs at least 2 × 2",
                      dark_exposures_s.size(), dark_frames_each);
  }
  if (points < 8 || !(low_fraction > 0 && low_fraction < 0.5) || !(high_factor > 1.2)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "sensor calibration: photon transfer of {} points (>= 8) from {} (0 … 0.5) "
                      "to {} (> 1.2) times the full-well exposure",
                      points, low_fraction, high_factor);
  }
  if (roi.width < 16 || roi.height < 16 || !(pilot_s > 0) || !(full_well_dn > 0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "sensor calibration: ROI {} × {} (at least 16 × 16), pilot {} s, full "
                      "well {} DN (both positive)",
                      roi.width, roi.height, pilot_s, full_well_dn);
  }
  GONIO_TRY(photon_transfer.validate());
  GONIO_TRY(dark.validate());
  return {};
}

Result<void> WhiteProcedureOptions::validate() const {
  if (poses.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "white reference: no poses of the standard");
  }
  if (roi_margin_px < 0) {
    return make_error(ErrorCode::kInvalidArgument, "white reference: roi_margin_px = {} < 0",
                      roi_margin_px);
  }
  GONIO_TRY(certificate.validate());
  GONIO_TRY(reference.validate());
  GONIO_TRY(bracket.validate());
  GONIO_TRY(merge.validate());
  GONIO_TRY(pipeline.validate());
  return {};
}

Result<GeometricCalibration> run_geometric_calibration(InstrumentDevices& d,
                                                       const MountRequest& mount,
                                                       const GeometricProcedureOptions& o,
                                                       const CaptureOptions& capture,
                                                       const ProcedureLog& log) {
  if (auto ok = o.validate(); !ok) {
    return make_error(std::move(ok).error().with_context("geometric calibration"));
  }
  return guarded<GeometricCalibration>(
      d, "geometric calibration", [&]() -> Result<GeometricCalibration> {
        StepTimes times;
        GeometricCalibrationInput input;
        input.intrinsics_options = o.intrinsics;
        input.gantry_options = o.gantry;
        input.mirror_options = o.mirror;
        int out_of_frame = 0;
        if (!o.intrinsics_poses.empty()) {
          GONIO_TRY(mount(Mount::kLargeChessboard));
          auto large = capture_board(d, o.intrinsics_poses, o.large_board, o, capture,
                                     "intrinsics board", times, &out_of_frame);
          if (!large) return make_error(std::move(large).error());
          for (GantryObservation& g : *large)
            input.intrinsics_views.push_back(std::move(g.view));
        }
        GONIO_TRY(mount(Mount::kChessboard));
        auto board =
            capture_board(d, o.board_poses, o.board, o, capture, "board", times, &out_of_frame);
        if (!board) return make_error(std::move(board).error());
        input.board = std::move(*board);
        if (o.intrinsics_poses.empty()) {
          for (const GantryObservation& g : input.board)
            input.intrinsics_views.push_back(g.view);
        }

        GONIO_TRY(mount(Mount::kMirror));
        int skipped = 0;
        auto mirror = capture_mirror(d, o, capture, times, &skipped);
        if (!mirror) return make_error(std::move(mirror).error());
        input.mirror = std::move(*mirror);

        auto g = calibrate_geometry(input);
        if (!g) return make_error(std::move(g).error());
        emit(log, fmt::format("geometric calibration: {} intrinsics views, {} board views, {} "
                              "highlights ({} board poses out of frame and {} mirror frames left "
                              "out), {} frames; intrinsics rms "
                              "{:.4f} px, fx {:.2f} ± {:.2f}, gantry reprojection rms {:.4f} px, "
                              "mirror rms {:.4f} px; {}",
                              input.intrinsics_views.size(), input.board.size(),
                              input.mirror.size(), out_of_frame, skipped, times.frames,
                              g->intrinsics_rms_px, g->intrinsics.fx, g->intrinsics_stddev[0],
                              g->reprojection_rms_px, g->mirror_rms_px, times.describe()));
        return g;
      });
}

Result<SensorCalibration> run_sensor_calibration(InstrumentDevices& d, const MountRequest& mount,
                                                 const SensorProcedureOptions& o,
                                                 const CaptureOptions& capture,
                                                 const ProcedureLog& log) {
  if (auto ok = o.validate(); !ok) return make_error(std::move(ok).error());
  return guarded<SensorCalibration>(d, "sensor calibration", [&]() -> Result<SensorCalibration> {
    StepTimes times;
    GONIO_TRY(mount(Mount::kWhiteStandard));
    const std::string where = fmt::format("the white standard at {}", pose_text(o.pose));
    auto joints = move(d, o.pose, times);
    if (!joints) return make_error(std::move(joints).error().with_context(where + ": moving"));
    auto limits = camera_roi_limits(d.camera, where);
    if (!limits) return make_error(std::move(limits).error());
    const Roi& r = o.roi;
    if (auto ok = d.camera.set_roi(limits->enclosing(r.x, r.y, r.x + r.width, r.y + r.height));
        !ok) {
      return make_error(std::move(ok).error().with_context(where + ": ROI"));
    }
    auto dark =
        capture_dark_series(d.camera, d.light, o.dark_exposures_s, o.dark_frames_each, capture);
    if (!dark) return make_error(std::move(dark).error().with_context("dark series"));
    for (const Exposure& e : *dark)
      times.add(e);

    // The pilot: the exposure that fills the well, shortened while the pilot itself is full.
    double pilot_s = o.pilot_s, t_full = 0;
    for (int k = 0; k < 6 && t_full == 0; ++k) {
      auto e = capture_one(d.camera, monitor_of(d.light), pilot_s, false, capture);
      if (!e) {
        return make_error(std::move(e).error().with_context(
            fmt::format("photon transfer: {}: pilot of {} s", where, pilot_s)));
      }
      times.add(*e);
      const double full = o.full_well_dn * format_scale(e->frame.meta.format);
      const double level = mean_level(e->frame);
      if (level > 0.8 * full) {
        pilot_s = std::max(10e-6, pilot_s / 8);
      } else if (level > 0) {
        t_full = e->exposure_s() * full / level;
      } else {
        return make_error(ErrorCode::kOutOfRange,
                          "photon transfer: {}: the pilot of {} s has no signal (mean {:.2f} DN "
                          "above black): is the shutter open and the lamp on?",
                          where, pilot_s, level);
      }
    }
    if (t_full == 0) {
      return make_error(ErrorCode::kOutOfRange, "photon transfer: {}: still saturated at {} s",
                        where, pilot_s);
    }
    std::vector<double> series;
    const double lo = o.low_fraction * t_full, hi = o.high_factor * t_full;
    for (int k = 0; k < o.points; ++k) {
      const double t = lo * std::pow(hi / lo, double(k) / (o.points - 1));
      series.push_back(std::clamp(t, 10e-6, 10.0));
    }
    auto flats = capture_series(d.camera, monitor_of(d.light), series, 2, false, capture);
    if (!flats) {
      return make_error(
          std::move(flats).error().with_context(fmt::format("photon transfer: {}", where)));
    }
    for (const Exposure& e : *flats)
      times.add(e);
    auto cal = calibrate_sensor(*dark, *flats, o.photon_transfer, o.dark);
    if (!cal) return make_error(std::move(cal).error());
    emit(log,
         fmt::format("sensor calibration: {} dark frames at {} times, {} photon-transfer frames "
                     "({:.3g} … {:.3g} s); K {:.4f} ± {:.4f} e⁻/DN, read noise {:.3f} ± {:.3f} "
                     "DN, black {:.3f} DN, dark current {:.3f} DN/s, saturation {:.1f} DN, PRNU "
                     "{:.4f}, linearity error {:.3f} %; {}",
                     dark->size(), o.dark_exposures_s.size(), flats->size(), lo, hi,
                     cal->conversion_gain_e_per_dn.value,
                     cal->conversion_gain_e_per_dn.standard_error, cal->read_noise_dn.value,
                     cal->read_noise_dn.standard_error, cal->dark.offset_dn.value,
                     cal->dark.rate_dn_per_s.value, cal->saturation_dn.value, cal->prnu_rms.value,
                     cal->linearity_error_pct.value, times.describe()));
    return cal;
  });
}

Result<WhiteMeasurement> run_white_reference(InstrumentDevices& d, const MountRequest& mount,
                                             const InstrumentGeometry& geometry,
                                             const SensorCalibration& sensor,
                                             const WhiteProcedureOptions& o,
                                             const CaptureOptions& capture,
                                             const ProcedureLog& log) {
  if (auto ok = o.validate(); !ok) return make_error(std::move(ok).error());
  return guarded<WhiteMeasurement>(d, "white reference", [&]() -> Result<WhiteMeasurement> {
    StepTimes times;
    PipelineCalibration pc;
    pc.geometry = geometry;
    auto pipeline = Pipeline::create(pc, o.pipeline);
    if (!pipeline) return make_error(std::move(pipeline).error());
    auto planner = BracketPlanner::create(sensor, o.bracket, o.merge);
    if (!planner) return make_error(std::move(planner).error());
    auto limits = camera_roi_limits(d.camera, "white reference");
    if (!limits) return make_error(std::move(limits).error());
    GONIO_TRY(mount(Mount::kWhiteStandard));
    std::vector<WhiteFrame> frames;
    WhiteMeasurement out;
    std::size_t exposures = 0;
    for (std::size_t k = 0; k < o.poses.size(); ++k) {
      const std::string label =
          fmt::format("pose {} of {} ({})", k + 1, o.poses.size(), pose_text(o.poses[k]));
      auto joints = move(d, o.poses[k], times);
      if (!joints) return make_error(std::move(joints).error().with_context(label + ": moving"));
      auto roi = sample_roi(*pipeline, *joints, *limits, o.roi_margin_px);
      if (!roi) return make_error(std::move(roi).error().with_context(label));
      if (auto ok = d.camera.set_roi(*roi); !ok) {
        return make_error(std::move(ok).error().with_context(label + ": ROI"));
      }
      auto mask = pipeline->sample_mask(*roi, *joints);
      if (!mask) return make_error(std::move(mask).error().with_context(label));
      auto bracket = capture_bracket(d.camera, monitor_of(d.light), *planner, *mask, capture);
      if (!bracket) return make_error(std::move(bracket).error().with_context(label));
      for (const Exposure& e : bracket->exposures)
        times.add(e);
      exposures += bracket->exposures.size();
      auto merged = merge_hdr(bracket->exposures, sensor, o.merge);
      if (!merged) return make_error(std::move(merged).error().with_context(label));
      frames.push_back({std::move(*merged), *joints});
      out.joints.push_back(*joints);
    }
    auto reference = measure_white_reference(frames, geometry, o.certificate, o.reference);
    if (!reference) return make_error(std::move(reference).error());
    out.reference = std::move(*reference);
    const WhiteReference& w = out.reference;
    emit(log, fmt::format("white reference: {} poses, {} exposures; C = {:.6g} ± {:.2g} "
                          "({:.1e} relative) from {} pixels, χ²/ν {:.3f}, flat field {}; {}",
                          o.poses.size(), exposures, w.constant, w.constant_sigma,
                          w.constant_sigma / w.constant, w.pixels, w.reduced_chi2,
                          to_string(w.flat_field_model), times.describe()));
    return out;
  });
}

Result<CalibrationSet> calibrate_instrument(InstrumentDevices& d, const MountRequest& mount,
                                            const InstrumentCalibrationOptions& o) {
  const auto start = Clock::now();
  // Ask for a mount only when it changes.
  std::optional<Mount> mounted;
  const MountRequest once = [&](Mount m) -> Result<void> {
    if (mounted == m) return {};
    if (auto ok = mount(m); !ok) {
      return make_error(
          std::move(ok).error().with_context(fmt::format("mounting {}", to_string(m))));
    }
    mounted = m;
    return {};
  };
  auto geometry = run_geometric_calibration(d, once, o.geometric, o.capture, o.log);
  if (!geometry) return make_error(std::move(geometry).error());
  auto sensor = run_sensor_calibration(d, once, o.sensor, o.capture, o.log);
  if (!sensor) return make_error(std::move(sensor).error());
  const InstrumentGeometry calibrated{geometry->intrinsics, geometry->gantry};
  auto white = run_white_reference(d, once, calibrated, *sensor, o.white, o.capture, o.log);
  if (!white) return make_error(std::move(white).error());
  GONIO_TRY(once(Mount::kSample));

  CalibrationSet set;
  set.instrument_name = o.instrument_name;
  set.instrument_config_hash = o.instrument_config_hash;
  set.set_geometry(*geometry);
  set.sensor_calibration = std::move(*sensor);
  set.sensor_calibration.points.clear();  // not stored (calibration_set.h)
  set.set_white_reference(white->reference, o.white.certificate, white->joints);
  emit(o.log, fmt::format("calibration complete in {:.1f} s",
                          std::chrono::duration<double>(Clock::now() - start).count()));
  return set;
}

}  // namespace gonio::acquisition
