// The accuracy requirements, end to end in process, against the simulator's truth:
// the instrument built with the errors (0.3° zero offsets, 0.1° axis tilts, 0.2 mm
// sample height); the sensor calibrated from its own dark and photon-transfer frames; every
// target bracketed by the planner on the sample's pixels and merged (hdr.h); the instrument
// constant measured from the white standard's merged bracket; patches compared with the
// simulator's f_r averaged over the same pixels. Nothing here is a stand-in: the frames are
// the simulated sensor's, noise included.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "accuracy_chain.h"
#include "gonio/brdf/factory.h"

namespace gonio::calibration {
namespace {

using namespace testing;

TEST(Accuracy, LambertianWithinHalfAPercentThroughTheWholeChain) {
  Chain chain;
  const auto patches = lambertian_run(chain);
  const Stats s = stats(patches);
  std::printf(
      "Lambertian ρ = 0.5: %zu patches, worst |f_r/(ρ/π) − 1| = %.2e, mean %.2e, "
      "z mean %.3f sd %.3f\n",
      s.n, s.worst, s.mean_rel, s.z_mean, s.z_sd);
  ASSERT_GT(s.n, 1000u);
  for (const PatchTruth& p : patches)  // the truth is 0.5/π wherever the sample is
    ASSERT_NEAR(p.truth, 0.5 / std::numbers::pi, 1e-12);
  EXPECT_LT(s.worst, 0.005);
  EXPECT_GT(s.z_sd, 0.8);
  EXPECT_LT(s.z_sd, 1.25);
}

TEST(Accuracy, ThreePercentLampDriftIsNormalisedAway) {
  Chain chain;
  chain.drift = true;
  const Stats s = stats(lambertian_run(chain));
  std::printf("with ±3 %% drift: %zu patches, worst %.2e, mean %.2e, z sd %.3f\n", s.n, s.worst,
              s.mean_rel, s.z_sd);
  EXPECT_GT(s.n, 1000u);
  EXPECT_LT(s.worst, 0.005);
  // The control: the same run without the monitor's normalisation misses by the drift.
  Chain control;
  control.drift = true;
  control.ignore_monitor = true;
  const Stats c = stats(lambertian_run(control));
  std::printf("the same without the monitor: worst %.2e, mean %.2e\n", c.worst, c.mean_rel);
  EXPECT_GT(c.worst, 0.01);
}

TEST(Accuracy, GlossyWithinTwoPercentOfTheTruthAndStatedSigmasHonest) {
  Chain chain;
  const std::vector<PatchTruth> all = glossy_run(chain);
  double low = 0, peak = 0;
  const Stats s = stats_near_peak(all, 1e-3, &low, &peak);
  std::printf(
      "glossy lambert+ggx (α = 0.2): %zu patches, truth %.3g … %.3g sr⁻¹; worst "
      "|f_r/truth − 1| = %.2e, mean %.2e, z mean %.3f sd %.3f\n",
      s.n, low, peak, s.worst, s.mean_rel, s.z_mean, s.z_sd);
  EXPECT_GT(s.n, 500u);
  EXPECT_LT(s.worst, 0.02);
  EXPECT_GT(s.z_sd, 0.8);
  EXPECT_LT(s.z_sd, 1.25);
}

}  // namespace
}  // namespace gonio::calibration
