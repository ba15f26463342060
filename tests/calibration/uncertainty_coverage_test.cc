// Do the fit's total standard errors cover the truth? Fifty simulated measurements, each
// with its own instrument (build errors, sensor seed: its fixed gain pattern), its own white
// standard (its true reflectance drawn within its certificate's ± 0.25 %), its own white
// reference (the instrument constant C measured from one noisy frame of the standard, with
// its standard error) and its own noisy frames of a glossy sample (Lambert ρ = 0.05 plus GGX
// k_s = 0.2, α = 0.2, the main job's) at four poses, through the pipeline and a lambert+ggx
// fit. The frames are the central 512 × 512 pixels, the part of the sample a fit needs (the
// whole sample costs the sanitiser build more than half the time for the same verdict). For every
// parameter, z = (fitted − truth) / total standard error must be within 2 in about 95 % of the
// runs, never beyond 4, with a spread (rms) within 0.7–1.3; the statistical standard errors alone,
// which ignore the scale error common to every sample of a run (C's and the certificate's), must
// not cover the amplitude parameters (else this test would not show the systematic term is needed).
// The pipeline gets the true geometry: the geometric calibration's errors are not part of this
// budget.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/measured_sample.h"
#include "pipeline_fixture.h"

namespace gonio::calibration {
namespace {

using namespace testing;

constexpr int kRuns = 50;
const char* const kNames[] = {"lambert.rho", "ggx.ks", "ggx.alpha"};
constexpr double kTruth[] = {0.05, 0.2, 0.2};

struct RunResult {
  double z_total[3] = {}, z_stat[3] = {};
  double stat[3] = {}, sys[3] = {};
  double rel_sigma_c = 0;
  std::size_t samples = 0;
};

// The white standard's certificate says R = 0.99 ± 0.25 % (k = 1); each run's standard truly
// has R drawn within that uncertainty, an error its measurement cannot see.
constexpr double kCertifiedR = 0.99, kCertificateSigma = 2.5e-3;

// The centre of the sensor, where the sample is at every pose of the test.
const sim::BinnedRoi kCentreRoi{384, 256, 512, 512, 1};

PipelineCalibration measured_calibration(const sim::SceneOptions& scene,
                                         const sim::SensorOptions& sensor,
                                         const InstrumentGeometry& geometry, std::uint64_t key) {
  std::mt19937_64 rng(key);
  const double true_r = kCertifiedR * (1 + kCertificateSigma * std::normal_distribution<>()(rng));
  CalibrationRig rig(scene, *sim::Material::white_standard(true_r), sensor);
  const WhiteFrame f{linear_from_frame(rig, kWhitePose, kCentreRoi, key), kWhitePose};
  WhiteReferenceOptions o;
  o.fit_flat_field = false;
  WhiteCertificate certificate;
  certificate.reflectance_factor = kCertifiedR;
  certificate.reflectance_factor_sigma = kCertifiedR * kCertificateSigma;
  auto ref = measure_white_reference({&f, 1}, geometry, certificate, o);
  EXPECT_TRUE(ref) << ref.error().message;
  PipelineCalibration c;
  c.geometry = geometry;
  c.instrument_constant = ref ? ref->constant : 1;
  c.instrument_constant_sigma = ref ? ref->constant_sigma : 0;
  c.certificate_relative_sigma = certificate.relative_sigma();
  c.prnu_rms = sensor.prnu_rms;  // what the sensor calibration measures
  return c;
}

RunResult one_run(int run) {
  const auto seed = static_cast<std::uint64_t>(1000 + run);
  const GantryParameters truth = random_build_errors(seed);
  const sim::SceneOptions scene = scene_options(truth);
  sim::SensorOptions sensor;
  sensor.seed = seed;
  const InstrumentGeometry geometry{to_intrinsics(scene.optics), truth};
  const PipelineCalibration cal = measured_calibration(scene, sensor, geometry, seed * 100);

  RunResult r;
  auto made = brdf::make_model("lambert+ggx");
  EXPECT_TRUE(made);
  if (!made) return r;
  const brdf::Model& model = *made;
  std::vector<double> params = model.default_parameters();
  for (int k = 0; k < 3; ++k)
    params[std::size_t(*model.find_parameter(kNames[k]))] = kTruth[k];
  auto material = sim::Material::analytic(model, params);
  EXPECT_TRUE(material) << material.error().message;
  if (!material) return r;
  CalibrationRig rig(scene, *material, sensor);
  brdf::SampleSet set = brdf::measured_sample_set("coverage");
  std::uint64_t frame = seed * 100 + 1;
  for (const Joints& j : {pose_for(30, 0, 30, 180), pose_for(20, 0, 45, 180),
                          pose_for(30, 0, 50, 160), pose_for(50, 0, 40, 190)}) {
    auto patches = process(linear_from_frame(rig, j, kCentreRoi, frame++), j, cal);
    EXPECT_TRUE(patches) << patches.error().message;
    if (!patches) continue;
    for (const PatchSample& p : *patches)
      if ((p.flags & kPatchRejectMask) == 0 && p.pixels > 0) brdf::append_measured(set, p);
  }
  r.samples = set.size();
  r.rel_sigma_c = cal.instrument_constant_sigma / cal.instrument_constant;
  auto data = brdf::make_fit_data(set);
  EXPECT_TRUE(data) << data.error().message;
  if (!data) return r;
  brdf::FitOptions o;
  o.threads = 1;
  auto fit = brdf::fit(model, *data, o);
  EXPECT_TRUE(fit && fit->covariance_ok && !fit->stderrs_total.empty())
      << (fit ? fit->covariance_message : fit.error().message);
  if (!fit || fit->stderrs_total.empty()) return r;
  for (int k = 0; k < 3; ++k) {
    const auto i = std::size_t(*model.find_parameter(kNames[k]));
    const double err = fit->params[i] - kTruth[k];
    r.z_total[k] = err / fit->stderrs_total[i];
    r.z_stat[k] = err / fit->stderrs[i];
    r.stat[k] = fit->stderrs[i];
    r.sys[k] = fit->stderrs_systematic[i];
  }
  return r;
}

TEST(UncertaintyCoverage, TotalStandardErrorsCoverTheTruthOverFiftyMeasurements) {
  // Two runs at a time (each is independent and seeded by its number).
  std::vector<RunResult> runs(kRuns);
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int run = next++; run < kRuns; run = next++)
      runs[std::size_t(run)] = one_run(run);
  };
  std::thread other(worker);
  worker();
  other.join();
  ASSERT_FALSE(::testing::Test::HasFailure());
  double rel_c = 0, samples = 0;
  for (const RunResult& r : runs) {
    rel_c += r.rel_sigma_c / kRuns;
    samples += double(r.samples) / kRuns;
  }
  std::printf(
      "%d runs, %.0f samples each on average; the scale's σ: C's %.2e on average and the "
      "certificate's %.2e\n",
      kRuns, samples, rel_c, kCertificateSigma);
  std::printf("%-12s %11s %11s %11s %7s %7s %7s %7s\n", "parameter", "statistical", "systematic",
              "total", "rms z", "|z|≤2", "max |z|", "rms z_s");
  for (int k = 0; k < 3; ++k) {
    double stat = 0, sys = 0, z2 = 0, zs2 = 0, worst = 0;
    int within = 0;
    for (const RunResult& r : runs) {
      stat += r.stat[k] / kRuns;
      sys += r.sys[k] / kRuns;
      z2 += r.z_total[k] * r.z_total[k] / kRuns;
      zs2 += r.z_stat[k] * r.z_stat[k] / kRuns;
      worst = std::max(worst, std::abs(r.z_total[k]));
      within += std::abs(r.z_total[k]) <= 2;
    }
    const double rms = std::sqrt(z2), rms_stat = std::sqrt(zs2);
    std::printf("%-12s %11.3g %11.3g %11.3g %7.2f %6d%% %7.2f %7.2f\n", kNames[k], stat, sys,
                std::hypot(stat, sys), rms, 100 * within / kRuns, worst, rms_stat);
    SCOPED_TRACE(kNames[k]);
    EXPECT_GE(within, 43);  // 95 % of 50 is 47.5; 43 or more but for a 0.1 % chance
    EXPECT_LT(worst, 4);
    EXPECT_GT(rms, 0.7);
    EXPECT_LT(rms, 1.3);
    // The amplitudes need the systematic term: without it their spread of z would leave
    // the band.
    if (k < 2) {
      EXPECT_GT(rms_stat, 1.3);
    }
  }
}

}  // namespace
}  // namespace gonio::calibration
