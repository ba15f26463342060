// gonio-bench-pipeline: how fast frames become BRDF samples, and how far that is from the
// machine's limit and from what a sweep needs.
//
// One target of a glossy sample (lambert+ggx, GGX α = 0.2) at a near-specular pose, the
// full 1280 × 1024 sensor: the bracket the planner chooses (simulated frames with noise),
// merged (calibration::merge_hdr), then processed into 16 × 16-pixel patches
// (calibration::Pipeline). Printed beside it:
//   - a memcpy of the bracket's bytes, the memory bandwidth for the same data in the same
//     run (the pipeline reads each frame once, so this is its floor);
//   - the camera's pixel rate: a USB 3.0 link carries about 400 MB/s of payload in practice
//     (5 Gb/s signalling with 8b/10b coding is 500 MB/s; protocol overhead takes the rest),
//     200 Mpx/s of 16-bit pixels, and the sweep's own rate: the bracket's pixels over its
//     exposure time plus the 0.2 s settle of docs/reference.md §1.5 (the motion not counted);
//   - the error of the patches against the simulator's f_r at each patch's position (the
//     pipeline corrects a patch's mean for the curvature of f_r over it; worst and rms
//     relative error, z-score spread), so that the speed is never quoted without it.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/calibration/white_reference.h"
#include "gonio/kinematics/ref4_geometry.h"
#include "gonio/sim/camera_scene.h"
#include "gonio/sim/sensor_model.h"

namespace {

using namespace gonio;
using Clock = std::chrono::steady_clock;

constexpr double kMonitorA = 1e-3;
constexpr double kElectronsPerDn = 2.5;

calibration::Exposure expose(const sim::SensorModel& sensor, const sim::RateImage& rates,
                             double t_s, std::uint64_t frame) {
  sim::ExposureSettings s;
  s.exposure_us = t_s * 1e6;
  auto f = sensor.expose(rates, s, frame, 2);
  calibration::Exposure e;
  e.frame.meta.exposure_us = s.exposure_us;
  e.frame.meta.gain_db = 0;
  e.frame.meta.black_level = 16;
  e.frame.meta.format = gonio::PixelFormat::kMono12;
  e.frame.meta.roi = {0, 0, f->width, f->height};
  e.frame.pixels.resize(std::size_t(f->width) * std::size_t(f->height));
  for (int y = 0; y < f->height; ++y) {
    for (int x = 0; x < f->width; ++x)
      e.frame.pixels[std::size_t(y) * f->width + x] = std::uint16_t(f->value(x, y));
  }
  e.monitor_a = kMonitorA;
  return e;
}

// The simulated sensor's parameters written down (its calibration is measured, and tested,
// in tests/calibration; here only the speed and the samples' error are of interest).
calibration::SensorCalibration sensor_truth() {
  calibration::SensorCalibration cal;
  cal.black_level = 16;
  cal.dark.black_level = 16;
  cal.dark.offset_dn = {16, 0.01, 8};
  cal.dark.rate_dn_per_s = {4, 0.003, 8};
  cal.dark.variance_at_zero_dn2 = {4 + 1.0 / 12, 0.04, 8};
  cal.dark.dark_shot_dn2_per_s = {1.6, 0.05, 8};
  cal.conversion_gain_e_per_dn = {2.5, 0.01, 24};
  cal.read_noise_dn = {2, 0.01, 8};
  cal.saturation_dn = {4010, 0.01, 2};
  return cal;
}

template <typename F>
double median_ms(int repeats, F&& f) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gonio-bench-pipeline: frames to BRDF samples, speed against error"};
  int repeats = 5;
  app.add_option("--repeats", repeats, "timed repetitions of each step (median printed)")
      ->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);

  // The instrument, nominal; the sample and its pose.
  brdf::Model model = *brdf::make_model("lambert+ggx");
  std::vector<double> params = model.default_parameters();
  params[std::size_t(*model.find_parameter("lambert.rho"))] = 0.05;
  params[std::size_t(*model.find_parameter("ggx.alpha"))] = 0.2;
  auto scene = sim::CameraScene::create({}, *sim::Material::analytic(model, params));
  auto sensor = sim::SensorModel::create({});
  const kinematics::Ref4Geometry ref4;
  const kinematics::Joints pose = *ref4.inverse({{30, 0}, {35, 180}}, 0);
  const sim::BinnedRoi full{0, 0, 1280, 1024, 1};
  const std::size_t pixels = 1280u * 1024u;

  // The instrument constant of the nominal instrument (camera_scene.h): e⁻/s per unit
  // f_r cos θ_i / r² on the axis, as DN/(s·A).
  calibration::PipelineCalibration cal;
  cal.instrument_constant = sim::CameraScene::axial_responsivity(
                                scene->options().optics, scene->options().camera_distance_m) *
                            scene->intensity_w_per_sr() / (kElectronsPerDn * kMonitorA);
  cal.prnu_rms = 0.005;  // the simulated sensor's (measured in tests/calibration)
  auto pipeline = calibration::Pipeline::create(cal);
  if (!pipeline) {
    std::fprintf(stderr, "%s\n", pipeline.error().message.c_str());
    return 1;
  }

  // The bracket the planner chooses, on the sample's pixels.
  const sim::RateImage rates = *scene->render(pose, {}, full, 2);
  const auto mask = *pipeline->sample_mask({0, 0, 1280, 1024}, pose);
  const calibration::SensorCalibration sensor_cal = sensor_truth();
  auto planner = calibration::BracketPlanner::create(sensor_cal, {});
  std::vector<calibration::Exposure> bracket;
  std::string reason;
  double plan_ms = 0;
  for (;;) {
    const auto t0 = Clock::now();
    auto step = planner->next(bracket, mask);
    plan_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!step) {
      std::fprintf(stderr, "%s\n", step.error().message.c_str());
      return 1;
    }
    if (step->state != calibration::BracketState::kExpose) {
      reason = step->reason;
      break;
    }
    bracket.push_back(expose(*sensor, rates, step->exposure_s, bracket.size() + 1));
  }
  double exposure_s = 0;
  for (const auto& e : bracket)
    exposure_s += e.exposure_s();

  // Timings.
  calibration::LinearImage merged;
  calibration::MergeOptions one, two;
  two.threads = 2;
  // Each timed merge allocates its own output and drops it, as the daemon's do: copying it
  // into one kept image made the figures depend on the allocator's state (which thread count
  // ran first), by up to 2×.
  const double merge1 =
      median_ms(repeats, [&] { (void)calibration::merge_hdr(bracket, sensor_cal, one); });
  const double merge2 =
      median_ms(repeats, [&] { (void)calibration::merge_hdr(bracket, sensor_cal, two); });
  merged = *calibration::merge_hdr(bracket, sensor_cal, one);
  std::vector<calibration::PatchSample> patches;
  double first_ms = 0;
  {
    auto fresh = calibration::Pipeline::create(cal);
    const auto t0 = Clock::now();
    patches = *fresh->process(merged, pose);
    first_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
  const double process_ms = median_ms(repeats, [&] { patches = *pipeline->process(merged, pose); });
  std::vector<std::uint16_t> copy(pixels * bracket.size());
  const double memcpy_ms = median_ms(repeats, [&] {
    for (std::size_t k = 0; k < bracket.size(); ++k)
      std::memcpy(copy.data() + k * pixels, bracket[k].frame.pixels.data(), pixels * 2);
  });

  // The samples' error against the truth at each complete, unflagged patch's position.
  const sim::ScenePose sp = scene->pose(pose);
  double worst = 0, sum2 = 0, sz = 0, sz2 = 0, peak = 0;
  std::vector<std::pair<const calibration::PatchSample*, double>> truth;
  for (const auto& p : patches) {
    if (p.flags != 0 || p.pixels != 256) continue;
    const double t = scene->trace(sp, {}, p.u_px + 0.5, p.v_px + 0.5).brdf;
    truth.emplace_back(&p, t);
    peak = std::max(peak, t);
  }
  std::size_t n = 0;
  for (const auto& [p, t] : truth) {
    if (t < 1e-3 * peak) continue;
    const double rel = p->brdf / t - 1;
    const double z = (p->brdf - t) / p->sigma;
    worst = std::max(worst, std::abs(rel));
    sum2 += rel * rel;
    sz += z;
    sz2 += z * z;
    ++n;
  }
  const double zm = sz / double(n);

  const double mpx = double(pixels) * double(bracket.size()) / 1e6;
  const double bytes_mb = mpx * 2;
  std::printf(
      "gonio-bench-pipeline: one target, 1280 x 1024, lambert+ggx (alpha 0.2) at "
      "(30, 0, 35, 180)\n");
  std::printf("bracket: %zu exposures, %.1f ms of exposure; %s (planner %.0f ms)\n", bracket.size(),
              exposure_s * 1e3, reason.c_str(), plan_ms);
  std::printf("%-34s %9s %12s\n", "step", "ms", "Mpx/s/core");
  std::printf("%-34s %9.1f %12.1f\n", "merge_hdr, 1 thread", merge1, mpx / (merge1 * 1e-3));
  std::printf("%-34s %9.1f %12.1f   (2 threads: %.1f Mpx/s)\n", "merge_hdr, 2 threads", merge2,
              mpx / (merge2 * 1e-3) / 2, mpx / (merge2 * 1e-3));
  std::printf("%-34s %9.1f %12.1f\n", "pipeline, first frame (ray table)", first_ms,
              1.31072 / (first_ms * 1e-3));
  std::printf("%-34s %9.1f %12.1f\n", "pipeline, each further frame", process_ms,
              1.31072 / (process_ms * 1e-3));
  std::printf("%-34s %9.2f %12.1f   (%.0f MB/s)\n", "memcpy of the bracket's frames", memcpy_ms,
              mpx / (memcpy_ms * 1e-3), bytes_mb / (memcpy_ms * 1e-3));
  const double per_target_ms = std::min(merge1, merge2) + process_ms;
  std::printf(
      "per target: %.1f ms of computing; the camera's USB 3.0 limit is 200 Mpx/s; the "
      "sweep delivers %.1f Mpx/s (exposure %.0f ms + settle 200 ms)\n",
      per_target_ms, mpx / (exposure_s + 0.2), exposure_s * 1e3);
  std::printf(
      "samples: %zu patches above 1e-3 of the peak; worst |f_r/truth - 1| = %.2e, rms "
      "%.2e; z mean %.3f, sd %.3f\n",
      n, worst, std::sqrt(sum2 / double(n)), zm,
      std::sqrt(std::max(0.0, sz2 / double(n) - zm * zm)));
  return 0;
}
