// The accuracy tests of accuracy_test.cc with the geometry an instrument has: the pipeline is
// given the intrinsics, the gantry and the light arm that the geometric calibration
// (calibrate_geometry: large-board intrinsics, board views, mirror scan) recovered from the
// same simulated instrument, not the simulator's truth; the white reference is measured
// through that geometry too. The same limits hold as with the true geometry: 0.5 % on a
// Lambertian sample over θ ≤ 60°, 2 % on a glossy one, and z = (f_r − truth)/σ spread as with
// the truth (sd 0.8–1.25). The patches' σ are statistical only, while the calibration's
// residual errors are common to the patches of a pose: what they leave is held as a bias,
// |mean z| below 0.25 (one run gave 0.05 and 0.08, against −0.007 with the true geometry).
// The control: the nominal geometry (what the pipeline would use without a calibration)
// misses the 0.5 %.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "accuracy_chain.h"
#include "geometric_rig.h"

namespace gonio::calibration {
namespace {

using namespace testing;

// z spread as with the true geometry, and the calibration's bias a small part of one σ.
void expect_z_as_with_the_truth(const Stats& s) {
  EXPECT_LT(std::abs(s.z_mean), 0.25);
  EXPECT_GT(s.z_sd, 0.8);
  EXPECT_LT(s.z_sd, 1.25);
}

class CalibratedAccuracy : public ::testing::Test {
 protected:
  // One geometric calibration of the accuracy chain's instrument, shared by the tests.
  static void SetUpTestSuite() {
    const Chain chain;
    const GeometricCalibrationInput input = simulated_calibration_input(chain.options);
    auto c = calibrate_geometry(input);
    ASSERT_TRUE(c) << c.error().message;
    std::printf(
        "geometric calibration: %zu intrinsics views, %zu board views, %zu highlights; "
        "rms %.4f / %.4f / %.4f px\n",
        input.intrinsics_views.size(), input.board.size(), input.mirror.size(),
        c->intrinsics_rms_px, c->reprojection_rms_px, c->mirror_rms_px);
    geometry_ = InstrumentGeometry{c->intrinsics, c->gantry};
  }

  static Chain calibrated_chain() {
    Chain chain;
    EXPECT_TRUE(geometry_.has_value());
    if (geometry_) chain.geometry = *geometry_;
    return chain;
  }

  static std::optional<InstrumentGeometry> geometry_;
};
std::optional<InstrumentGeometry> CalibratedAccuracy::geometry_;

TEST_F(CalibratedAccuracy, LambertianWithinHalfAPercent) {
  Chain chain = calibrated_chain();
  const Stats s = stats(lambertian_run(chain));
  std::printf(
      "Lambertian ρ = 0.5, calibrated geometry: %zu patches, worst |f_r/(ρ/π) − 1| = %.2e, "
      "mean %.2e, z mean %.3f sd %.3f\n",
      s.n, s.worst, s.mean_rel, s.z_mean, s.z_sd);
  EXPECT_GT(s.n, 1000u);
  EXPECT_LT(s.worst, 0.005);
  EXPECT_LT(std::abs(s.mean_rel), 1e-3);
  expect_z_as_with_the_truth(s);
}

TEST_F(CalibratedAccuracy, GlossyWithinTwoPercent) {
  Chain chain = calibrated_chain();
  const std::vector<PatchTruth> all = glossy_run(chain);
  double low = 0, peak = 0;
  const Stats s = stats_near_peak(all, 1e-3, &low, &peak);
  std::printf(
      "glossy lambert+ggx (α = 0.2), calibrated geometry: %zu patches, truth %.3g … %.3g "
      "sr⁻¹; worst |f_r/truth − 1| = %.2e, mean %.2e, z mean %.3f sd %.3f\n",
      s.n, low, peak, s.worst, s.mean_rel, s.z_mean, s.z_sd);
  EXPECT_GT(s.n, 500u);
  EXPECT_LT(s.worst, 0.02);
  expect_z_as_with_the_truth(s);
}

// Without a calibration the pipeline would take the nominal chain and the reference camera:
// the instrument's build errors then show, so the two tests above can fail.
TEST_F(CalibratedAccuracy, TheNominalGeometryMisses) {
  Chain chain;
  chain.geometry = InstrumentGeometry{};
  chain.check_constant = false;  // C is off too (6·10⁻⁴ in one run): the geometry is wrong
  const Stats s = stats(lambertian_run(chain));
  std::printf("Lambertian ρ = 0.5, nominal geometry: %zu patches, worst %.2e, mean %.2e\n", s.n,
              s.worst, s.mean_rel);
  EXPECT_GT(s.worst, 0.005);
}

}  // namespace
}  // namespace gonio::calibration
