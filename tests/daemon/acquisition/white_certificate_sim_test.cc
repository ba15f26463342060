// The white standard's certificate on a real-transport instrument: gonio-sim's standard has
// R(0°/45°) = 0.95, not the 0.99 a certificate-less calibration assumes. The white reference
// procedure (run_white_reference) measures it twice, once with no certificate and once with
// R = 0.95 stated; each constant goes into the simulator's truth calibration (geometry and
// sensor exact, calibration_set.h) and the default sample (Lambertian, ρ = 0.5) is measured
// through capture_bracket, merge_hdr and the Pipeline. With the certificate the sample's
// albedo is within 0.5 % of the truth; without it, it is off by the factor 0.99/0.95 (+4.2 %).
// The certificate's uncertainty reaches the samples' systematic σ.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "gonio/acquisition/capture.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/calibration/hdr.h"
#include "gonio/calibration/pipeline.h"
#include "gonio/instrument/instrument.h"
#include "gonio/sim/truth_calibration.h"
#include "sim_instrument.h"

namespace gonio::acquisition {
namespace {

using namespace gonio::calibration;

constexpr double kStandardR = 0.95;  // gonio-sim's standard in this test

// What one calibration gives on the sample.
struct Albedo {
  double ratio = 0;    // mean f_r / (ρ/π) over the complete unflagged patches
  double rel_sys = 0;  // their σ_sys / f_r
  int patches = 0;
};

class WhiteCertificateOnGonioSim : public ::testing::Test {
 protected:
  WhiteCertificateOnGonioSim()
      : sim_("ref4-white-certificate.toml",
             {.replace = gonio::testing::kNoDrift,
              .append = "[sim.camera]\nwhite_reflectance = 0.95\n"},
             "20") {}

  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(sim_.open());
    devices_.emplace(InstrumentDevices{sim_.gantry(), sim_.light(), sim_.camera()});
    truth_ = sim::truth_calibration(sim_.config().instrument, "white-certificate-test");
    capture_.frame_timeout = sim_.config().camera->timeout;
  }

  MountRequest mounter() {
    return [this](Mount m) -> Result<void> {
      const char* what = m == Mount::kWhiteStandard ? "white" : "sample";
      const std::string reply = sim_.process().control(std::string("camera material ") + what);
      if (reply.rfind("ok", 0) != 0)
        return make_error(ErrorCode::kIo, "gonio-sim: camera material {}: {}", what, reply);
      return {};
    };
  }

  // The calibration with the white reference measured under `certificate`.
  CalibrationSet calibrated_with(const WhiteCertificate& certificate) {
    WhiteProcedureOptions o;
    o.certificate = certificate;
    auto white = run_white_reference(*devices_, mounter(), truth_.to_pipeline().geometry,
                                     truth_.sensor(), o, capture_);
    EXPECT_TRUE(white) << white.error().message;
    CalibrationSet set = truth_;
    if (white) set.set_white_reference(white->reference, certificate, white->joints);
    return set;
  }

  // The sample, mounted again, at θ_i = 20°, θ_o = 40°.
  Albedo measure(const CalibrationSet& set) {
    Albedo a;
    auto mounted = mounter()(Mount::kSample);
    EXPECT_TRUE(mounted) << mounted.error().message;
    auto pipeline = Pipeline::create(set.to_pipeline());
    EXPECT_TRUE(pipeline) << pipeline.error().message;
    auto planner = BracketPlanner::create(set.sensor(), {});
    EXPECT_TRUE(planner) << planner.error().message;
    if (!pipeline || !planner) return a;
    auto moved = sim_.gantry().move_to(kinematics::DirectionPair{{20, 0}, {40, 180}});
    EXPECT_TRUE(moved) << moved.error().message;
    if (!moved) return a;
    const Joints joints = moved->final_position;
    auto limits = sim_.camera().roi_limits();
    EXPECT_TRUE(limits) << limits.error().message;
    if (!limits) return a;
    auto roi = sample_roi(*pipeline, joints, *limits);
    EXPECT_TRUE(roi && sim_.camera().set_roi(*roi));
    if (!roi) return a;
    auto mask = pipeline->sample_mask(*roi, joints);
    EXPECT_TRUE(mask) << mask.error().message;
    if (!mask) return a;
    auto bracket =
        capture_bracket(sim_.camera(), monitor_of(sim_.light()), *planner, *mask, capture_);
    EXPECT_TRUE(bracket) << bracket.error().message;
    if (!bracket) return a;
    auto merged = merge_hdr(bracket->exposures, set.sensor());
    EXPECT_TRUE(merged) << merged.error().message;
    if (!merged) return a;
    auto patches = pipeline->process(*merged, joints);
    EXPECT_TRUE(patches) << patches.error().message;
    if (!patches) return a;
    const int bin = pipeline->options().bin_px;
    double sum = 0, sys = 0;
    for (const PatchSample& p : *patches) {
      if (p.flags != 0 || p.pixels != bin * bin) continue;
      sum += p.brdf;
      sys += p.sigma_sys / p.brdf;
      ++a.patches;
    }
    if (a.patches == 0) return a;
    a.ratio = sum / a.patches / (0.5 / std::numbers::pi);
    a.rel_sys = sys / a.patches;
    return a;
  }

  gonio::testing::SimInstrument sim_;
  std::optional<InstrumentDevices> devices_;
  CalibrationSet truth_;
  CaptureOptions capture_;
};

TEST_F(WhiteCertificateOnGonioSim, TheAlbedoIsRightOnlyWithTheStandardsCertificate) {
  const Albedo without = measure(calibrated_with(WhiteCertificate{}));
  WhiteCertificate stated;
  stated.reflectance_factor = kStandardR;
  stated.reflectance_factor_sigma = 0.003;
  stated.serial = "SIM-95";
  stated.certificate_date = "2026-11-30";
  const CalibrationSet set = calibrated_with(stated);
  const Albedo with = measure(set);
  std::printf(
      "no certificate (R = 0.99 assumed): f_r/(ρ/π) = %.5f over %d patches, σ_sys/f_r = "
      "%.2e\ncertificate R = 0.95 ± 0.003:      f_r/(ρ/π) = %.5f over %d patches, "
      "σ_sys/f_r = %.2e\n",
      without.ratio, without.patches, without.rel_sys, with.ratio, with.patches, with.rel_sys);
  ASSERT_GT(without.patches, 100);
  ASSERT_GT(with.patches, 100);
  EXPECT_NEAR(with.ratio, 1, 0.005);
  EXPECT_NEAR(without.ratio, 0.99 / kStandardR, 0.005);
  EXPECT_GT(std::abs(without.ratio - 1), 0.03);
  // The certificate's 0.3 % relative uncertainty dominates the systematic σ.
  EXPECT_NEAR(with.rel_sys,
              std::hypot(0.003 / kStandardR, set.white.constant_sigma / set.white.constant), 1e-9);
  EXPECT_LT(without.rel_sys, 1e-3);
  EXPECT_EQ(set.white.serial, "SIM-95");
  EXPECT_EQ(set.white.certificate_date, "2026-11-30");
}

}  // namespace
}  // namespace gonio::acquisition
