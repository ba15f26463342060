// One attempt at one target (docs/daemon.md, "Per target"):
//
//   move      Gantry::move_to the stored joints (the planner solved them with the gantry's
//             own kinematics; the stored azimuth turn is kept, so a resumed run goes where an
//             uninterrupted one would); the gantry waits out the settle time
//   expose    the sample's ROI at the pose the encoders report (acquisition::sample_roi) set
//             on the camera, the pipeline's sample mask over it, `repeats` brackets
//             (acquisition::capture_bracket, the run's BracketPlanner)
//   pipeline  each bracket merged (merge_hdr), the repeats averaged, Pipeline::process, its
//             directions and points turned from the rotation stage's frame into the sample's
//   commit    the frames (cropped to the sample's ROI) and the samples, one transaction
//
// A pause-now, an abort, an emergency stop or the engine's shutdown ends the attempt at once
// (the gantry's stop request ends the move; the monitor reads between frames fail), and
// nothing of it is stored: the target is measured again, from its move, later.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine_impl.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/store/records.h"
#include "store_rows.h"

namespace gonio::engine {
namespace {

using Clock = std::chrono::steady_clock;

// The pipeline's directions and points are in the rotation stage's frame (the one that turns
// with ψ); the plan's targets and the stored samples are in the sample's, whose x axis is at
// x_axis_deg in the stage's (docs/plan.md): azimuths less x_axis_deg, points turned by
// −x_axis_deg. A direction along the normal keeps φ = 0 (kinematics::to_direction's rule).
void to_sample_frame(std::vector<calibration::PatchSample>& patches, double x_axis_deg) {
  if (x_axis_deg == 0) return;
  const auto azimuth = [x_axis_deg](double phi) {
    double a = std::fmod(phi - x_axis_deg, 360.0);
    if (a < 0) a += 360.0;
    return a >= 360.0 ? 0.0 : a;  // -tiny + 360 rounds to 360
  };
  const double c = std::cos(x_axis_deg * std::numbers::pi / 180);
  const double s = std::sin(x_axis_deg * std::numbers::pi / 180);
  for (calibration::PatchSample& p : patches) {
    if (p.theta_i_deg > 0) p.phi_i_deg = azimuth(p.phi_i_deg);
    if (p.theta_o_deg > 0) p.phi_o_deg = azimuth(p.phi_o_deg);
    const double x = p.x_mm, y = p.y_mm;
    p.x_mm = c * x + s * y;
    p.y_mm = -s * x + c * y;
  }
}

// The repeats of a target, each merged on its own, averaged: the mean rate, the variance of
// the mean, the flags of any, the exposures used in all.
calibration::LinearImage average(std::vector<calibration::LinearImage> images) {
  calibration::LinearImage out = std::move(images.front());
  const std::size_t n = images.size();
  if (n == 1) return out;
  const double inv = 1.0 / double(n);
  for (std::size_t k = 1; k < n; ++k) {
    const calibration::LinearImage& im = images[k];
    for (std::size_t i = 0; i < out.rate.size(); ++i) {
      out.rate[i] += im.rate[i];
      out.variance[i] += im.variance[i];
      out.flags[i] |= im.flags[i];
      out.used[i] = static_cast<std::uint8_t>(std::min(255, out.used[i] + im.used[i]));
    }
  }
  for (std::size_t i = 0; i < out.rate.size(); ++i) {
    out.rate[i] = static_cast<float>(out.rate[i] * inv);
    out.variance[i] = static_cast<float>(out.variance[i] * inv * inv);
  }
  return out;
}

}  // namespace

acquisition::MonitorReader RunEngine::Impl::monitor() {
  return [this]() -> Result<double> {
    if (interrupt)
      return make_error(ErrorCode::kStopped, "interrupted (pause, abort or emergency stop)");
    if (light == nullptr) return 1.0;  // no monitor: rates per second only
    return light->monitor_current();
  };
}

// One attempt at a target as named steps over the attempt's own state: the stage being
// timed, the joints the encoders report, the sample's ROI and mask, the dark reference due,
// the exposures, the merged patches. Each step returns nullopt to go on, or how the attempt
// ended.
class RunEngine::Impl::TargetMeasurement {
 public:
  TargetMeasurement(Impl& m, int index)
      : m_(m),
        r_(*m.run),
        t_(r_.targets[std::size_t(index)]),
        index_(index),
        t0_(Clock::now()),
        mark_(t0_),
        started_utc_(store::utc_now()),
        pair_{{t_.spec.theta_i_deg, t_.spec.phi_i_deg}, {t_.spec.theta_o_deg, t_.spec.phi_o_deg}},
        joints_(t_.spec.joints) {}

  TargetAttempt run() {
    if (auto end = white_reference()) return std::move(*end);
    if (auto end = move()) return std::move(*end);
    if (auto end = prepare_exposures()) return std::move(*end);
    if (auto end = expose()) return std::move(*end);
    if (auto end = process()) return std::move(*end);
    return commit();
  }

 private:
  using Step = std::optional<TargetAttempt>;

  // The stage being timed ends; `s` begins, and the status shows it.
  void stage(TargetStage s) {
    const auto now = Clock::now();
    if (timing_ != nullptr) *timing_ = std::chrono::duration<double>(now - mark_).count();
    mark_ = now;
    timing_ = s == TargetStage::kMove       ? &out_.move_s
              : s == TargetStage::kExpose   ? &out_.expose_s
              : s == TargetStage::kPipeline ? &out_.pipeline_s
                                            : &out_.commit_s;
    std::lock_guard lock(m_.mutex);
    if (m_.status.run) m_.status.run->current = CurrentTarget{index_, s, pair_, joints_};
  }

  TargetAttempt finish(TargetOutcome o, std::string error = {}) {
    if (timing_ != nullptr) *timing_ = std::chrono::duration<double>(Clock::now() - mark_).count();
    out_.outcome = m_.interrupt && o != TargetOutcome::kCommitted ? TargetOutcome::kInterrupted : o;
    out_.error = std::move(error);
    out_.wall_s = std::chrono::duration<double>(Clock::now() - t0_).count();
    return std::move(out_);
  }

  TargetAttempt suspended(Tripped why) {
    out_.tripped = std::move(why);
    return finish(TargetOutcome::kSuspended);
  }

  // A device that is gone faults the engine; a step that failed because the light went (a
  // frame with no monitor current) is a suspension; anything else fails this attempt.
  TargetAttempt failed(const Error& e, std::string_view step) {
    if (step != "move" && !m_.interrupt) {
      if (auto tripped = m_.check_suspenders(false); tripped && *tripped)
        return suspended(**tripped);
    }
    const std::string what = fmt::format("{}: {}", step, e.message);
    if (e.code == ErrorCode::kIo) return finish(TargetOutcome::kFault, "device lost: " + what);
    return finish(TargetOutcome::kFailed, what);
  }

  // A white reference due before this target (the operator mounts the standard and then the
  // sample again; the gantry goes to the standard's poses and back).
  Step white_reference() {
    if (auto white = m_.white_reference_before(index_); !white) {
      if (m_.interrupt) return finish(TargetOutcome::kInterrupted);
      return failed(white.error(), "white reference");
    }
    return std::nullopt;
  }

  // The move, with its settle; the joints are then where the encoders say the gantry is.
  Step move() {
    stage(TargetStage::kMove);
    auto moved = m_.gantry().move_to(joints_);
    if (!moved) {
      if (m_.interrupt) return finish(TargetOutcome::kInterrupted);
      if (moved.error().code == ErrorCode::kDeviceFault) {
        if (!m_.options.suspenders.axis_fault)
          return finish(TargetOutcome::kFault, "move: " + moved.error().message);
        return suspended({SuspendCause::kAxis, moved.error().message});
      }
      return failed(moved.error(), "move");
    }
    joints_ = moved->final_position;
    return std::nullopt;
  }

  // The shutter open, the sample's ROI at this pose on the camera, the pipeline's mask over
  // it; a dark reference due before this target (at its pose and ROI), then the dark model
  // this target's bracket and merge use.
  Step prepare_exposures() {
    stage(TargetStage::kExpose);
    if (m_.light != nullptr) {
      if (auto open = m_.light->set_shutter(true); !open) return failed(open.error(), "shutter");
    }
    auto roi =
        acquisition::sample_roi(*r_.roi_pipeline, joints_, r_.roi_limits, m_.options.roi_margin_px);
    if (!roi) return failed(roi.error(), "sample ROI");
    out_.roi = *roi;
    if (auto set = m_.camera->set_roi(*roi); !set) return failed(set.error(), "camera ROI");
    auto mask = r_.pipeline->sample_mask(*roi, joints_);
    if (!mask) return failed(mask.error(), "sample mask");
    mask_ = std::move(*mask);
    auto dark = m_.dark_reference_before(index_);
    if (!dark) return failed(dark.error(), "dark reference");
    dark_ = std::move(*dark);
    if (auto used = m_.use_dark_for(index_, dark_ ? &*dark_ : nullptr); !used)
      return failed(used.error(), "dark reference");
    return std::nullopt;
  }

  // `repeats` brackets; then whether the light held (a target measured while the lamp went
  // off is not a sample).
  Step expose() {
    for (int rep = 0; rep < r_.repeats; ++rep) {
      auto bracket = acquisition::capture_bracket(*m_.camera, m_.monitor(), *r_.bracket, mask_,
                                                  m_.options.capture);
      if (!bracket) {
        return failed(bracket.error(),
                      r_.repeats > 1 ? fmt::format("expose, repeat {} of {}", rep + 1, r_.repeats)
                                     : std::string("expose"));
      }
      for (calibration::Exposure& e : bracket->exposures)
        out_.exposures.push_back(std::move(e));
      repeat_end_.push_back(out_.exposures.size());
    }
    if (m_.interrupt) return finish(TargetOutcome::kInterrupted);
    if (auto tripped = m_.check_suspenders(false); !tripped)
      return failed(tripped.error(), "light source");
    else if (*tripped)
      return suspended(**tripped);
    return std::nullopt;
  }

  // Each bracket merged, the repeats averaged, the image to patch samples.
  Step process() {
    stage(TargetStage::kPipeline);
    std::vector<calibration::LinearImage> merged;
    std::size_t begin = 0;
    for (const std::size_t end : repeat_end_) {
      std::span<const calibration::Exposure> one(out_.exposures.data() + begin, end - begin);
      auto image = calibration::merge_hdr(one, r_.calibration.sensor, m_.options.merge);
      if (!image) return failed(image.error(), "HDR merge");
      merged.push_back(std::move(*image));
      begin = end;
    }
    auto patches = r_.pipeline->process(average(std::move(merged)), joints_);
    if (!patches) return failed(patches.error(), "pipeline");
    patches_ = std::move(*patches);
    to_sample_frame(patches_, r_.plan.sample.x_axis_deg);
    return std::nullopt;
  }

  // The frames (cropped to the sample's ROI), the samples and the dark reference in one
  // transaction; a commit the disk reserve refuses suspends the run.
  TargetAttempt commit() {
    stage(TargetStage::kCommit);
    store::TargetCommit commit;
    commit.target = index_;
    commit.started_utc = started_utc_;
    commit.frames = frame_inputs(out_.exposures, out_.roi);
    std::uint64_t frame_bytes = 0;
    for (const store::FrameInput& f : commit.frames)
      frame_bytes += f.pixels.size_bytes();
    if (dark_) commit.references.push_back(*dark_);
    std::size_t non_finite = 0;
    for (const calibration::PatchSample& p : patches_) {
      if (p.finite())
        commit.samples.push_back(p);  // the MeasuredSample part
      else
        ++non_finite;  // a patch without a usable pixel has no value (pipeline.h)
    }
    Result<void> committed;
    {
      std::lock_guard store_lock(m_.store_mutex);
      committed = m_.store->commit_target(r_.info.id, commit);
    }
    if (!committed) {
      if (committed.error().code != ErrorCode::kRefused) return failed(committed.error(), "store");
      m_.reserve_needed_bytes = 2 * frame_bytes + 64 * 1024;
      return suspended({SuspendCause::kDisk, "disk reserve reached: " + committed.error().message});
    }
    if (dark_) m_.reference_stored(*dark_);
    t_.state = store::TargetState::kDone;
    t_.attempts += 1;
    t_.started_utc = started_utc_;
    out_.samples = static_cast<int>(commit.samples.size());
    if (non_finite > 0) {
      m_.log(spdlog::level::debug, LogLine("patches_without_value").add("count", non_finite),
             r_.info.id, index_);
    }
    return finish(TargetOutcome::kCommitted);
  }

  Impl& m_;
  RunContext& r_;
  store::TargetInfo& t_;
  const int index_;
  const Clock::time_point t0_;
  Clock::time_point mark_;
  double* timing_ = nullptr;  // the stage being timed
  const std::string started_utc_;
  const kinematics::DirectionPair pair_;
  kinematics::Joints joints_;
  TargetAttempt out_;
  std::vector<std::uint8_t> mask_;
  std::optional<store::ReferenceMeasurement> dark_;
  std::vector<std::size_t> repeat_end_;
  std::vector<calibration::PatchSample> patches_;
};

TargetAttempt RunEngine::Impl::measure_target(int index) {
  return TargetMeasurement(*this, index).run();
}

}  // namespace gonio::engine
