#include "daemon_overhead_probes.h"

#include <chrono>
#include <functional>

#include "gonio/acquisition/procedure.h"
#include "gonio/instrument/instrument.h"

namespace gonio::bench {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

Result<std::vector<ProbeFigure>> probe_light_source(const instrument::InstrumentConfig& config,
                                                    int repeats) {
  instrument::DeviceFactory factory(config);
  auto light = factory.open_light();
  if (!light) return make_error(light.error());
  drivers::LightSource& l = **light;
  std::vector<ProbeFigure> out;
  auto time = [&](const std::string& what,
                  const std::function<Result<void>()>& call) -> Result<void> {
    ProbeFigure f{what, {}};
    for (int i = 0; i < repeats; ++i) {
      const auto t0 = Clock::now();
      GONIO_TRY(call());
      f.seconds.add(seconds_since(t0));
    }
    out.push_back(std::move(f));
    return {};
  };
  GONIO_TRY(
      time("light: set_shutter(true) (SCPI `SHUT OPEN`)", [&] { return l.set_shutter(true); }));
  GONIO_TRY(time("light: set_shutter(false)", [&] { return l.set_shutter(false); }));
  GONIO_TRY(time("light: lamp_on() (`OUTP?`)", [&]() -> Result<void> {
    auto on = l.lamp_on();
    if (!on) return make_error(on.error());
    return {};
  }));
  GONIO_TRY(time("light: monitor_current() (`MEAS:MON?`)", [&]() -> Result<void> {
    auto a = l.monitor_current();
    if (!a) return make_error(a.error());
    return {};
  }));
  return out;
}

Result<std::vector<ProbeFigure>> probe_geometry(const calibration::CalibrationSet& calibration,
                                                const calibration::PipelineOptions& options,
                                                const std::vector<kinematics::Joints>& targets,
                                                int roi_margin_px) {
  auto roi_pipeline = calibration::Pipeline::create(calibration.to_pipeline(), options);
  if (!roi_pipeline) return make_error(roi_pipeline.error());
  auto mask_pipeline = calibration::Pipeline::create(calibration.to_pipeline(), options);
  if (!mask_pipeline) return make_error(mask_pipeline.error());
  ProbeFigure first_roi{"geometry: sample_roi, the first target (the sensor's ray table built)",
                        {}};
  ProbeFigure roi{"geometry: sample_roi (sample mask over the whole sensor, then the ROI)", {}};
  ProbeFigure mask{"geometry: Pipeline::sample_mask over the target's ROI", {}};
  // No camera here: ROIs on any pixel (a camera's steps grow them by less than a step).
  const calibration::CameraIntrinsics& camera = calibration.intrinsics;
  const RoiLimits limits = RoiLimits::any(camera.width_px, camera.height_px);
  // Three passes over the targets, for more than one figure per target on a shared machine.
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t k = 0; k < targets.size(); ++k) {
      auto t0 = Clock::now();
      auto r = acquisition::sample_roi(*roi_pipeline, targets[k], limits, roi_margin_px);
      if (!r) return make_error(r.error());
      (pass == 0 && k == 0 ? first_roi : roi).seconds.add(seconds_since(t0));
      t0 = Clock::now();
      auto m = mask_pipeline->sample_mask(*r, targets[k]);
      if (!m) return make_error(m.error());
      mask.seconds.add(seconds_since(t0));
    }
  }
  return std::vector<ProbeFigure>{first_roi, roi, mask};
}

}  // namespace gonio::bench
