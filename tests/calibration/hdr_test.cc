// HDR merge and bracket planner against the simulated sensor's truth: the true rate of a
// pixel is Φ · PRNU / K₀ per monitor ampere (DN/(s·A)), Φ the scene's electrons per second.
#include "gonio/calibration/hdr.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "gonio/brdf/factory.h"
#include "sensor_series.h"

namespace gonio::calibration {
namespace {

using testing::CalibrationRig;
using ::testing::HasSubstr;
using testing::measured_calibration;
using testing::RigShot;
using testing::sensor_rig;
using testing::small_roi;
using testing::uniform_rates;

constexpr double kK0 = 2.5;
constexpr double kMonitorA = 1e-3;  // the rig's monitor at nominal output

// Φ from `peak` down to peak · 10^−decades, log-spaced over the pixels in row-major order.
sim::RateImage ramp_rates(const sim::BinnedRoi& roi, double peak, double decades) {
  sim::RateImage r = uniform_rates(roi, 0);
  const std::size_t n = r.electrons_per_s.size();
  for (std::size_t i = 0; i < n; ++i)
    r.electrons_per_s[i] = peak * std::pow(10.0, -decades * double(i) / double(n - 1));
  return r;
}

std::vector<Exposure> bracket(const sim::RateImage& rates, const std::vector<double>& times_s,
                              std::uint64_t first_frame, double lamp = 1.0) {
  sim::RateImage lit = rates;
  for (double& e : lit.electrons_per_s)
    e *= lamp;
  std::vector<Exposure> out;
  for (std::size_t k = 0; k < times_s.size(); ++k) {
    RigShot shot;
    shot.exposure_us = times_s[k] * 1e6;
    shot.frame_number = first_frame + k;
    shot.lamp.relative_output = lamp;
    out.push_back(sensor_rig().to_exposure(lit, shot));
  }
  return out;
}

// The simulator's truth in the merge's units.
std::vector<double> true_rates(const sim::RateImage& rates) {
  std::vector<double> t(rates.electrons_per_s.size());
  for (int y = 0; y < rates.roi.height; ++y) {
    for (int x = 0; x < rates.roi.width; ++x) {
      const std::size_t i = std::size_t(y) * rates.roi.width + x;
      t[i] = rates.electrons_per_s[i] *
             sensor_rig().sensor().prnu_factor(rates.roi.offset_x + x, rates.roi.offset_y + y) /
             kK0 / kMonitorA;
    }
  }
  return t;
}

struct ZStats {
  double mean = 0, sd = 0, bias_snr100 = 0, bias_snr50 = 0;
  std::size_t n = 0, n_snr100 = 0, n_snr50 = 0;
};

ZStats z_stats(const LinearImage& img, const std::vector<double>& truth) {
  ZStats s;
  double sum = 0, sum2 = 0, bias = 0, bias50 = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (img.flags[i] != 0) continue;
    const double sigma = std::sqrt(double(img.variance[i]));
    const double z = (img.rate[i] - truth[i]) / sigma;
    sum += z;
    sum2 += z * z;
    ++s.n;
    const double rel = (img.rate[i] - truth[i]) / truth[i];
    if (img.rate[i] / sigma > 100) {
      bias += rel;
      ++s.n_snr100;
    }
    if (img.rate[i] / sigma > 50) {
      bias50 += rel;
      ++s.n_snr50;
    }
  }
  s.mean = sum / double(s.n);
  s.sd = std::sqrt(sum2 / double(s.n) - s.mean * s.mean);
  s.bias_snr100 = bias / double(s.n_snr100);
  s.bias_snr50 = bias50 / double(s.n_snr50);
  return s;
}

const std::vector<double> kBracket = {1e-4, 1e-3, 1e-2, 1e-1, 1.0};
constexpr double kPeak = 5e7;  // e⁻/s: half the well in 0.1 ms, saturated at 1 ms

TEST(HdrMerge, RecoversFiveDecadesWithinTheStatedSigma) {
  const SensorCalibration& cal = measured_calibration();
  const sim::RateImage rates = ramp_rates(small_roi(), kPeak, 5);
  const auto frames = bracket(rates, kBracket, 5000);
  auto img = merge_hdr(frames, cal);
  ASSERT_TRUE(img) << img.error().message;
  const auto truth = true_rates(rates);
  const ZStats z = z_stats(*img, truth);
  std::printf(
      "z over %zu pixels: mean %.4f sd %.4f; relative bias where SNR > 100 (%zu "
      "pixels) %.2e, where SNR > 50 (%zu pixels) %.2e\n",
      z.n, z.mean, z.sd, z.n_snr100, z.bias_snr100, z.n_snr50, z.bias_snr50);
  EXPECT_EQ(z.n, truth.size());  // nothing flagged: the dim end has 200 DN in 1 s
  EXPECT_LT(std::abs(z.mean), 0.05);
  EXPECT_GT(z.sd, 0.9);
  EXPECT_LT(z.sd, 1.1);
  // The well (10 000 e⁻) caps one exposure's SNR near 100: SNR > 100 needs two exposures
  // with the pixel near the top of both, a few hundred pixels of the ramp.
  EXPECT_GT(z.n_snr100, 200u);
  EXPECT_LT(std::abs(z.bias_snr100), 1e-3);
  EXPECT_GT(z.n_snr50, truth.size() / 4);
  EXPECT_LT(std::abs(z.bias_snr50), 1e-3);

  // Pixels saturated at 1 ms (expected value above the well) but well below saturation at
  // 0.1 ms use the 0.1 ms exposure alone, and are still right within their σ.
  int checked = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double dn_short = truth[i] * kMonitorA * 1e-4;
    const double dn_long = truth[i] * kMonitorA * 1e-3;
    if (dn_long > 4100 && dn_short < 3000) {
      ++checked;
      ASSERT_EQ(img->used[i], 1) << "pixel " << i;
      ASSERT_LT(std::abs(img->rate[i] - truth[i]), 5 * std::sqrt(img->variance[i]));
    }
  }
  EXPECT_GT(checked, 500);
  // The dimmest pixels use the longer exposures only (the short ones are below the floor).
  EXPECT_GE(img->used.back(), 1);
  EXPECT_LE(img->used.back(), 3);
  EXPECT_EQ(img->roi, (gonio::Roi{64, 32, 256, 64}));
}

TEST(HdrMerge, FlagsSaturatedAndNoSignalPixels) {
  const SensorCalibration& cal = measured_calibration();
  sim::RateImage rates = uniform_rates(small_roi(128, 32), 1e5);
  for (std::size_t i = 0; i < rates.electrons_per_s.size(); ++i) {
    if (i % 4 == 0) rates.electrons_per_s[i] = 1e10;  // 1e6 e⁻ in 0.1 ms: beyond the well
    if (i % 4 == 1) rates.electrons_per_s[i] = 0;
  }
  const auto frames = bracket(rates, kBracket, 6000);
  auto img = merge_hdr(frames, cal);
  ASSERT_TRUE(img) << img.error().message;
  const auto truth = true_rates(rates);
  std::size_t no_signal = 0, zeros = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (i % 4 == 0) {
      ASSERT_EQ(img->flags[i], kPixelSaturated) << i;
      ASSERT_EQ(img->used[i], 0);
      ASSERT_LT(img->rate[i], truth[i]);                         // a lower bound
      ASSERT_GT(img->rate[i], 0.9 * 4000 / (1e-4 * kMonitorA));  // near the well in 0.1 ms
    } else if (i % 4 == 1) {
      ++zeros;
      if (img->flags[i] & kPixelNoSignal) ++no_signal;
      ASSERT_FALSE(img->flags[i] & kPixelSaturated);
      ASSERT_TRUE(std::isfinite(img->rate[i]) && img->variance[i] > 0);
    } else {
      ASSERT_EQ(img->flags[i], 0) << i;
      ASSERT_LT(std::abs(img->rate[i] - truth[i]), 5 * std::sqrt(img->variance[i]));
    }
  }
  // The floor is 3 σ of the longest exposure's dark noise: a zero pixel passes it 0.13 % of
  // the time.
  EXPECT_GE(double(no_signal), 0.99 * double(zeros));
}

TEST(HdrMerge, MonitorNormalisesLampDrift) {
  const SensorCalibration& cal = measured_calibration();
  const sim::RateImage rates = ramp_rates(small_roi(), kPeak, 5);
  auto a = merge_hdr(bracket(rates, kBracket, 7000, 1.0), cal);
  auto b = merge_hdr(bracket(rates, kBracket, 8000, 1.03), cal);
  ASSERT_TRUE(a && b);
  double sum = 0, sum2 = 0, rel = 0;
  std::size_t n = 0, n_rel = 0;
  for (std::size_t i = 0; i < a->rate.size(); ++i) {
    const double z = (b->rate[i] - a->rate[i]) / std::sqrt(a->variance[i] + b->variance[i]);
    sum += z;
    sum2 += z * z;
    ++n;
    if (a->rate[i] / std::sqrt(a->variance[i]) > 100) {
      rel += b->rate[i] / a->rate[i] - 1;
      ++n_rel;
    }
  }
  const double mean = sum / double(n), sd = std::sqrt(sum2 / double(n) - mean * mean);
  std::printf("lamp 1.03 vs 1.00: z mean %.4f sd %.4f, rate ratio − 1 = %.2e\n", mean, sd,
              rel / double(n_rel));
  EXPECT_LT(std::abs(mean), 0.05);
  EXPECT_GT(sd, 0.9);
  EXPECT_LT(sd, 1.1);
  EXPECT_LT(std::abs(rel / double(n_rel)), 1e-3);  // not the 3 % of the lamp
}

TEST(HdrMerge, ThreadsDoNotChangeTheResult) {
  const sim::RateImage rates = ramp_rates(small_roi(), kPeak, 5);
  const auto frames = bracket(rates, kBracket, 9000);
  MergeOptions three;
  three.threads = 3;
  auto one = merge_hdr(frames, measured_calibration());
  auto many = merge_hdr(frames, measured_calibration(), three);
  ASSERT_TRUE(one && many);
  EXPECT_EQ(one->rate, many->rate);
  EXPECT_EQ(one->variance, many->variance);
  EXPECT_EQ(one->flags, many->flags);
  EXPECT_EQ(one->used, many->used);
}

TEST(HdrMerge, DarkFramesAlongsideReplaceTheModel) {
  const sim::RateImage rates = ramp_rates(small_roi(), kPeak, 5);
  auto frames = bracket(rates, kBracket, 10000);
  const auto darks = testing::dark_series(kBracket, 11000);  // two at each time
  frames.insert(frames.end(), darks.begin(), darks.end());
  MergeOptions o;
  o.use_dark_frames = true;
  auto img = merge_hdr(frames, measured_calibration(), o);
  ASSERT_TRUE(img) << img.error().message;
  auto model = merge_hdr(frames, measured_calibration());  // darks ignored
  ASSERT_TRUE(model);
  const auto truth = true_rates(rates);
  const ZStats z = z_stats(*img, truth);
  std::printf("with dark frames: z mean %.4f sd %.4f\n", z.mean, z.sd);
  EXPECT_LT(std::abs(z.mean), 0.05);
  EXPECT_GT(z.sd, 0.9);
  EXPECT_LT(z.sd, 1.1);
  // Two dark frames carry half a frame's dark noise into each exposure: at the dim end
  // (200 DN in 1 s, σ² = 80 + 5.7 DN²) the variance grows by 5.7/2 DN², 3 %.
  double with = 0, without = 0;
  for (std::size_t i = truth.size() - 2000; i < truth.size(); ++i) {
    with += img->variance[i];
    without += model->variance[i];
  }
  EXPECT_GT(with / without, 1.015);
  EXPECT_LT(with / without, 1.06);
}

// A dark model with a per-pixel offset map over a larger region than the frames' (the full
// sensor, a target's sample region inside it) is read at the frames' pixels: the merge equals
// the one with the map cut to the frames' ROI, and a map that does not cover them is refused.
TEST(HdrMerge, AnOffsetMapOverALargerRegionIsReadAtTheFramesPixels) {
  const sim::RateImage rates = ramp_rates(small_roi(), kPeak, 5);
  const auto frames = bracket(rates, kBracket, 10000);
  const gonio::Roi roi = frames.front().frame.meta.roi;
  SensorCalibration wide = measured_calibration();
  DarkModel& d = wide.dark;
  d.roi = {roi.x - 16, roi.y - 8, roi.width + 48, roi.height + 24};
  d.non_uniform = true;
  d.offset_map.resize(std::size_t(d.roi.width) * std::size_t(d.roi.height));
  for (int y = 0; y < d.roi.height; ++y)  // a pattern of ±3 DN about the offset
    for (int x = 0; x < d.roi.width; ++x)
      d.offset_map[std::size_t(y) * std::size_t(d.roi.width) + std::size_t(x)] =
          float(d.offset_dn.value + 3 * std::sin(0.37 * x + 0.11 * y));
  SensorCalibration exact = wide;
  exact.dark.roi = roi;
  exact.dark.offset_map.clear();
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x)
      exact.dark.offset_map.push_back(
          d.offset_map[std::size_t(y + roi.y - d.roi.y) * std::size_t(d.roi.width) +
                       std::size_t(x + roi.x - d.roi.x)]);
  auto from_wide = merge_hdr(frames, wide);
  ASSERT_TRUE(from_wide) << from_wide.error().message;
  auto from_exact = merge_hdr(frames, exact);
  ASSERT_TRUE(from_exact) << from_exact.error().message;
  ASSERT_EQ(from_wide->rate.size(), from_exact->rate.size());
  EXPECT_TRUE(from_wide->rate == from_exact->rate);
  EXPECT_TRUE(from_wide->variance == from_exact->variance);
  // The pattern matters: without the map the rates differ.
  auto flat = merge_hdr(frames, measured_calibration());
  ASSERT_TRUE(flat);
  EXPECT_FALSE(flat->rate == from_wide->rate);
  // A map that misses the frames' last column is refused, naming both regions.
  SensorCalibration short_map = wide;
  short_map.dark.roi.width = roi.x + roi.width - 1 - short_map.dark.roi.x;
  short_map.dark.offset_map.resize(std::size_t(short_map.dark.roi.width) *
                                   std::size_t(short_map.dark.roi.height));
  auto refused = merge_hdr(frames, short_map);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("offset map covers"), std::string::npos)
      << refused.error().message;
}

TEST(HdrMerge, RefusesBadInputNamingTheExposureAndField) {
  const SensorCalibration& cal = measured_calibration();
  const auto frames = bracket(uniform_rates(small_roi(32, 8), 1e5), {1e-3, 1e-2, 1e-1, 1.0}, 12000);
  const auto fails_with = [&](std::vector<Exposure> f, const std::string& what) {
    auto r = merge_hdr(f, cal);
    ASSERT_FALSE(r) << what;
    EXPECT_THAT(r.error().message, HasSubstr(what));
  };
  fails_with({}, "no exposures");
  {
    SensorCalibration broken = cal;
    broken.dark.variance_at_zero_dn2.value = 0;
    auto r = merge_hdr(frames, broken);
    ASSERT_FALSE(r);
    EXPECT_THAT(r.error().message, HasSubstr("dark variance at zero exposure is 0 DN²"));
  }
  auto f = frames;
  f[2].frame.meta.gain_db = 6;
  fails_with(f, "exposure 2: gain 6 dB differs from exposure 0's 0 dB");
  f = frames;
  f[1].frame.meta.roi.x = 10;
  fails_with(f, "exposure 1: ROI");
  f = frames;
  f[3].frame.meta.format = gonio::PixelFormat::kMono8;
  fails_with(f, "exposure 3: pixel format Mono8 differs");
  f = frames;
  f[1].frame.meta.exposure_us = 0;
  fails_with(f, "exposure 1: exposure_us = 0");
  f = frames;
  f[3].frame.meta.exposure_us = -100;
  fails_with(f, "exposure 3: exposure_us = -100");
  f = frames;
  f[2].monitor_a = 0;
  fails_with(f, "exposure 2: monitor_a = 0 A");
  f = frames;
  f[0].monitor_a = -1e-3;
  fails_with(f, "exposure 0: monitor_a = -0.001 A");
  f = frames;
  f[1].monitor_a = 1e-40;  // t · m beyond any instrument, where the weights would not be finite
  fails_with(f, "exposure 1: exposure 0.01 s at a monitor reading of 1e-40 A");
  f = frames;
  f[1].frame.pixels.pop_back();
  fails_with(f, "exposure 1: 255 pixels for a 32 × 8 ROI");
  f = frames;
  for (Exposure& e : f)
    e.frame.meta.black_level = 20;
  fails_with(f, "exposure 0: black level 20 DN differs from the sensor calibration's 16 DN");
  f = frames;
  for (Exposure& e : f)
    e.dark = true;
  fails_with(f, "all 4 exposures are dark frames");
  MergeOptions o;
  o.threads = 0;
  auto r = merge_hdr(frames, cal, o);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("threads = 0"));
}

// --- The planner ---------------------------------------------------------------------

struct PlanRun {
  std::vector<Exposure> taken;
  std::vector<BracketStep> steps;
};

// Runs the planner to its end, exposing `rates` at every planned time.
PlanRun run_planner(const BracketPlanner& planner, const sim::RateImage& rates,
                    std::span<const std::uint8_t> mask, const CalibrationRig& rig,
                    std::uint64_t first_frame) {
  PlanRun run;
  for (int guard = 0; guard < 40; ++guard) {
    auto step = planner.next(run.taken, mask);
    EXPECT_TRUE(step) << step.error().message;
    if (!step) break;
    run.steps.push_back(*step);
    if (step->state != BracketState::kExpose) break;
    RigShot shot;
    shot.exposure_us = step->exposure_s * 1e6;
    shot.frame_number = first_frame + run.taken.size();
    run.taken.push_back(rig.to_exposure(rates, shot));
  }
  return run;
}

void expect_within_limits(const PlanRun& run, const BracketOptions& o) {
  double total = 0;
  for (const BracketStep& s : run.steps) {
    std::printf("  %s\n", s.reason.c_str());
    if (s.state != BracketState::kExpose) continue;
    EXPECT_GE(s.exposure_s, 10e-6);
    EXPECT_LE(s.exposure_s, 10.0);
    total += s.exposure_s;
  }
  EXPECT_LE(total, o.max_total_exposure_s * (1 + 1e-12));
}

// The planner with the default options run to its end on a uniform 64 × 16 scene of `rate`
// e⁻/s (frames numbered from `first_frame`), every exposure within the options' limits.
PlanRun plan_uniform_scene(double rate, std::uint64_t first_frame) {
  const BracketOptions o;
  auto planner = BracketPlanner::create(measured_calibration(), o);
  EXPECT_TRUE(planner) << planner.error().message;
  if (!planner) return {};
  PlanRun run =
      run_planner(*planner, uniform_rates(small_roi(64, 16), rate), {}, sensor_rig(), first_frame);
  expect_within_limits(run, o);
  return run;
}

TEST(BracketPlanner, GlossySceneReachesTheTargetSnr) {
  auto model = brdf::make_model("lambert+ggx");
  ASSERT_TRUE(model);
  std::vector<double> params = model->default_parameters();
  const auto alpha = model->find_parameter("ggx.alpha");
  ASSERT_TRUE(alpha);
  params[std::size_t(*alpha)] = 0.2;
  auto material = sim::Material::analytic(*model, params);
  ASSERT_TRUE(material) << material.error().message;
  CalibrationRig rig({}, *material);
  const sim::Joints specular{30, -30, 0, 0};  // θ_i = θ_o = 30°, mirror direction
  RigShot render;
  render.roi = {0, 0, 640, 512, 2};  // the whole sensor, 2 × 2 binned
  const sim::RateImage rates = rig.rates(specular, render);
  std::vector<std::uint8_t> mask(rates.hits.size());
  for (std::size_t i = 0; i < mask.size(); ++i)
    mask[i] = rates.hits[i] == sim::SurfaceHit::kSample;
  ASSERT_GT(std::accumulate(mask.begin(), mask.end(), std::size_t{0}), 10000u);

  BracketOptions o;
  auto planner = BracketPlanner::create(measured_calibration(), o);
  ASSERT_TRUE(planner) << planner.error().message;
  const PlanRun run = run_planner(*planner, rates, mask, rig, 20000);
  expect_within_limits(run, o);
  ASSERT_FALSE(run.steps.empty());
  const BracketStep& last = run.steps.back();
  EXPECT_EQ(last.state, BracketState::kComplete) << last.reason;
  EXPECT_THAT(last.reason, HasSubstr("complete: dimmest 1 % reach SNR 100"));
  EXPECT_GE(last.dim_snr, 100);
  EXPECT_LE(last.saturated_fraction, o.max_saturated_fraction);
  EXPECT_GE(run.taken.size(), 2u);  // the highlight and the diffuse part need a bracket
}

TEST(BracketPlanner, TooDimSceneStopsAtTheTotalLimit) {
  // 20 e⁻/s over a dark current of 10 e⁻/s: SNR 100 would take hours.
  const PlanRun run = plan_uniform_scene(20, 30000);
  ASSERT_FALSE(run.steps.empty());
  const BracketStep& last = run.steps.back();
  EXPECT_EQ(last.state, BracketState::kStopped);
  EXPECT_THAT(last.reason, HasSubstr("stopped: total exposure limit 4 s reached"));
  EXPECT_THAT(last.reason, HasSubstr("dimmest pixels at SNR"));
  EXPECT_GT(last.dim_snr, 2);
  EXPECT_LT(last.dim_snr, 20);
  EXPECT_GT(last.total_exposure_s, 0.9 * BracketOptions{}.max_total_exposure_s);
}

TEST(BracketPlanner, TooBrightPilotShortens) {
  // 5e7 e⁻/s fills the well in 0.2 ms: the 10 ms pilot saturates everything.
  const PlanRun run = plan_uniform_scene(5e7, 40000);
  ASSERT_GE(run.steps.size(), 3u);
  EXPECT_THAT(run.steps[0].reason, HasSubstr("pilot: 10 ms"));
  EXPECT_DOUBLE_EQ(run.steps[0].exposure_s, 0.01);
  EXPECT_THAT(run.steps[1].reason,
              HasSubstr("shorter: 100.00 % of the pixels saturate at 10 ms (allowed 0.1 %)"));
  EXPECT_DOUBLE_EQ(run.steps[1].exposure_s, 0.0025);
  const BracketStep& last = run.steps.back();
  EXPECT_EQ(last.state, BracketState::kComplete) << last.reason;
  double shortest = 1;
  for (const Exposure& e : run.taken)
    shortest = std::min(shortest, e.exposure_s());
  EXPECT_LT(shortest * 5e7, 10000);  // the shortest is below the well
}

TEST(BracketPlanner, RefusesBadOptionsAndMasks) {
  BracketOptions o;
  o.step_factor = 1;
  auto p = BracketPlanner::create(measured_calibration(), o);
  ASSERT_FALSE(p);
  EXPECT_THAT(p.error().message, HasSubstr("step_factor = 1"));
  o = {};
  o.max_exposure_s = 1e-6;
  p = BracketPlanner::create(measured_calibration(), o);
  ASSERT_FALSE(p);
  EXPECT_THAT(p.error().message, HasSubstr("max_exposure_s"));

  auto planner = BracketPlanner::create(measured_calibration(), {});
  ASSERT_TRUE(planner);
  const auto frames = bracket(uniform_rates(small_roi(32, 8), 1e5), {1e-3}, 50000);
  std::vector<std::uint8_t> mask(10, 1);
  auto step = planner->next(frames, mask);
  ASSERT_FALSE(step);
  EXPECT_THAT(step.error().message, HasSubstr("mask has 10 values for a 32 × 8 ROI"));
  auto bad = frames;
  bad[0].monitor_a = 0;
  step = planner->next(bad);
  ASSERT_FALSE(step);
  EXPECT_THAT(step.error().message, HasSubstr("exposure 0: monitor_a = 0"));
}

}  // namespace
}  // namespace gonio::calibration
