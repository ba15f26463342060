// The accuracy tests' chain, in process against the simulator's truth: the instrument built
// with the issue's errors (0.3° zero offsets, 0.1° axis tilts, 0.2 mm sample height); the
// sensor calibrated from its own dark and photon-transfer frames; every target bracketed by
// the planner on the sample's pixels and merged (hdr.h); the instrument constant measured
// from the white standard's merged bracket; patches compared with the simulator's f_r at the
// same pixels. Shared by accuracy_test (the true geometry) and calibrated_accuracy_test (the
// geometry from the geometric calibration).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/calibration/white_reference.h"
#include "pipeline_fixture.h"
#include "sensor_series.h"

namespace gonio::calibration::testing {

// The lamp's relative output at the n-th exposure of a run: constant, or drifting by ±3 %.
inline double lamp_output(bool drift, std::uint64_t n) {
  return drift ? 1.0 + 0.03 * std::sin(0.7 * double(n)) : 1.0;
}

struct Chain {
  GantryParameters truth = issue_errors();
  sim::SceneOptions options = scene_options(truth);
  // The geometry the pipeline is given: the instrument's true one by default;
  // calibrated_accuracy_test gives it the geometric calibration's.
  InstrumentGeometry geometry{to_intrinsics(options.optics), truth};
  const SensorCalibration& sensor = measured_calibration();
  bool drift = false;
  bool ignore_monitor = false;  // the control: pretend the lamp is steady
  std::uint64_t frames = 1;     // keys the noise and the drift
  bool check_constant = true;   // C within 5·10⁻⁴ of the truth (steady lamp, monitor used)

  // The bracket of one target as the planner directs it, merged.
  LinearImage capture(const CalibrationRig& rig, const Joints& joints,
                      std::span<const std::uint8_t> mask, std::string* reason = nullptr) {
    const sim::RateImage nominal = rig.rates(joints, {.roi = kSampleRoi});
    auto planner = BracketPlanner::create(sensor, BracketOptions{});
    EXPECT_TRUE(planner) << planner.error().message;
    if (!planner) return {};
    std::vector<Exposure> taken;
    for (;;) {
      auto step = planner->next(taken, mask);
      EXPECT_TRUE(step) << step.error().message;
      if (!step || step->state != BracketState::kExpose) {
        EXPECT_TRUE(step && step->state == BracketState::kComplete)
            << (step ? step->reason : step.error().message);
        if (reason && step) *reason = step->reason;
        break;
      }
      RigShot shot;
      shot.roi = kSampleRoi;
      shot.exposure_us = step->exposure_s * 1e6;
      shot.frame_number = frames++;
      shot.lamp.relative_output = lamp_output(drift, shot.frame_number);
      sim::RateImage rates = nominal;  // the scene is linear in the lamp's output
      for (double& r : rates.electrons_per_s)
        r *= shot.lamp.relative_output;
      Exposure e = rig.to_exposure(rates, shot);
      if (ignore_monitor) e.monitor_a = kMonitorA;
      taken.push_back(std::move(e));
    }
    auto merged = merge_hdr(taken, sensor);
    EXPECT_TRUE(merged) << merged.error().message;
    return merged ? std::move(*merged) : LinearImage{};
  }

  PipelineCalibration calibrate() {
    CalibrationRig white(options, *sim::Material::white_standard(0.99));
    PipelineCalibration c;
    c.geometry = geometry;
    auto probe = Pipeline::create(c);
    EXPECT_TRUE(probe) << probe.error().message;
    if (!probe) return c;
    auto mask = probe->sample_mask(to_roi(kSampleRoi), kWhitePose);
    EXPECT_TRUE(mask) << mask.error().message;
    if (!mask) return c;
    const WhiteFrame f{capture(white, kWhitePose, *mask), kWhitePose};
    WhiteReferenceOptions o;
    o.fit_flat_field = false;
    auto ref = measure_white_reference({&f, 1}, geometry, {}, o);
    EXPECT_TRUE(ref) << ref.error().message;
    if (!ref) return c;
    c.instrument_constant = ref->constant;
    c.instrument_constant_sigma = ref->constant_sigma;
    c.prnu_rms = sensor.prnu_rms.value;
    const double true_c = true_constant(white.scene());
    std::printf("white standard: C = %.6g ± %.2g (σ_C/C = %.2g), %zu pixels; C/truth − 1 = %.2g\n",
                ref->constant, ref->constant_sigma, ref->constant_sigma / ref->constant,
                ref->pixels, ref->constant / true_c - 1);
    if (check_constant && !ignore_monitor && !drift) {
      EXPECT_NEAR(ref->constant / true_c, 1, 5e-4);
    }
    return c;
  }
};

struct PatchTruth {
  PatchSample patch;
  double truth = 0;
};

// The complete, unflagged patches of one target with the simulator's f_r at each patch's
// image position (the pipeline's value after its curvature correction, patch_curvature.h;
// the simulator's pixel centres are at half-integers, the pipeline's at integers).
inline std::vector<PatchTruth> measure(Chain& chain, const CalibrationRig& rig, Pipeline& pipeline,
                                       const Joints& joints, std::string* reason = nullptr) {
  auto mask = pipeline.sample_mask(to_roi(kSampleRoi), joints);
  EXPECT_TRUE(mask) << mask.error().message;
  if (!mask) return {};
  const LinearImage image = chain.capture(rig, joints, *mask, reason);
  auto patches = pipeline.process(image, joints);
  EXPECT_TRUE(patches) << patches.error().message;
  if (!patches) return {};
  const sim::ScenePose pose = rig.scene().pose(joints);
  const int bin = pipeline.options().bin_px;
  std::vector<PatchTruth> out;
  for (const PatchSample& p : *patches) {
    if (p.flags != 0 || p.pixels != bin * bin) continue;
    out.push_back({p, rig.scene().trace(pose, {}, p.u_px + 0.5, p.v_px + 0.5).brdf});
  }
  return out;
}

struct Stats {
  std::size_t n = 0;
  double worst = 0, mean_rel = 0, z_mean = 0, z_sd = 0;
};

inline Stats stats(const std::vector<PatchTruth>& v, double floor = 0) {
  Stats s;
  double sz = 0, sz2 = 0, sr = 0;
  for (const PatchTruth& p : v) {
    if (p.truth < floor) continue;
    const double rel = p.patch.brdf / p.truth - 1;
    const double z = (p.patch.brdf - p.truth) / p.patch.sigma;
    s.worst = std::max(s.worst, std::abs(rel));
    sr += rel;
    sz += z;
    sz2 += z * z;
    ++s.n;
  }
  s.mean_rel = sr / double(s.n);
  s.z_mean = sz / double(s.n);
  s.z_sd = std::sqrt(std::max(0.0, sz2 / double(s.n) - s.z_mean * s.z_mean));
  return s;
}

// The statistics of the patches whose truth is at least `fraction` of the largest (the
// glossy runs' lobe, where the noise floor does not dominate), and the truth's range.
inline Stats stats_near_peak(const std::vector<PatchTruth>& v, double fraction, double* low,
                             double* peak) {
  *peak = 0;
  *low = 1e300;
  for (const PatchTruth& p : v) {
    *peak = std::max(*peak, p.truth);
    *low = std::min(*low, p.truth);
  }
  return stats(v, fraction * *peak);
}

// Poses with θ_i, θ_o ≤ 60° over the whole sample (the edge pixels of the sample at the
// extreme poses reach about 62°; the issue's limit is on the directions, so check it).
inline std::vector<Joints> poses() {
  return {pose_for(0, 0, 30, 180),   pose_for(20, 0, 45, 180), pose_for(55, 0, 10, 0),
          pose_for(30, 45, 55, 200), pose_for(45, 0, 45, 180), pose_for(50, 0, 50, 140)};
}

inline std::vector<PatchTruth> lambertian_run(Chain& chain) {
  const PipelineCalibration cal = chain.calibrate();
  auto pipeline = Pipeline::create(cal);
  EXPECT_TRUE(pipeline) << pipeline.error().message;
  if (!pipeline) return {};
  CalibrationRig rig(chain.options, *sim::Material::lambertian(0.5));
  std::vector<PatchTruth> all;
  for (const Joints& j : poses()) {
    for (PatchTruth& p : measure(chain, rig, *pipeline, j)) {
      if (p.patch.theta_i_deg <= 60 && p.patch.theta_o_deg <= 60) all.push_back(p);
    }
  }
  return all;
}

// A glossy sample (Lambert ρ 0.05 + GGX α 0.2) at four poses, two of them near the mirror
// direction and one off the plane of incidence; each pose's bracket printed.
inline std::vector<PatchTruth> glossy_run(Chain& chain) {
  const PipelineCalibration cal = chain.calibrate();
  auto pipeline = Pipeline::create(cal);
  EXPECT_TRUE(pipeline) << pipeline.error().message;
  if (!pipeline) return {};
  brdf::Model model = *brdf::make_model("lambert+ggx");
  std::vector<double> params = model.default_parameters();
  params[std::size_t(*model.find_parameter("lambert.rho"))] = 0.05;
  params[std::size_t(*model.find_parameter("ggx.alpha"))] = 0.2;
  auto material = sim::Material::analytic(model, params);
  EXPECT_TRUE(material) << material.error().message;
  if (!material) return {};
  CalibrationRig rig(chain.options, *material);
  std::vector<PatchTruth> all;
  for (const Joints& j : {pose_for(30, 0, 30, 180), pose_for(45, 0, 40, 180),
                          pose_for(20, 0, 60, 180), pose_for(60, 0, 20, 120)}) {
    std::string reason;
    const auto v = measure(chain, rig, *pipeline, j, &reason);
    std::printf("  pose (%.1f, %.1f, %.1f, %.1f): %zu patches; %s\n", j.light_deg, j.detector_deg,
                j.tilt_deg, j.azimuth_deg, v.size(), reason.c_str());
    all.insert(all.end(), v.begin(), v.end());
  }
  return all;
}

}  // namespace gonio::calibration::testing
