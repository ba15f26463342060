// The engine's pieces without devices: structured log lines, the nominal sensor of
// uncalibrated runs, the options' validation, a run's next target and ETA.
#include <gtest/gtest.h>

#include <cmath>

#include "gonio/engine/engine.h"
#include "gonio/engine/nominal_sensor.h"
#include "run_context.h"
#include "structured_log.h"

namespace gonio::engine {
namespace {

TEST(LogLine, WritesKeyValuePairsAndQuotesWhatNeedsIt) {
  const LogLine line = LogLine("target_committed")
                           .add("run", std::int64_t{3})
                           .add("target", 12)
                           .add("samples", std::size_t{187})
                           .add("duration_s", 0.84)
                           .add("ok", true)
                           .add("reason", "lamp off")
                           .add("quote", "say \"hi\"\nnow")
                           .add("empty", "");
  EXPECT_EQ(line.str(),
            "event=target_committed run=3 target=12 samples=187 duration_s=0.84 ok=true "
            "reason=\"lamp off\" quote=\"say \\\"hi\\\"\\nnow\" empty=\"\"");
}

TEST(NominalSensor, GivesTheReferenceCameraInEachFormat) {
  const NominalSensor n;
  auto m12 = nominal_sensor_calibration(n, gonio::PixelFormat::kMono12, 0, 16);
  ASSERT_TRUE(m12) << m12.error().message;
  EXPECT_DOUBLE_EQ(m12->conversion_gain_e_per_dn.value, 2.5);
  EXPECT_DOUBLE_EQ(m12->read_noise_dn.value, 2.0);
  EXPECT_DOUBLE_EQ(m12->dark.offset_dn.value, 16);
  EXPECT_DOUBLE_EQ(m12->dark.rate_dn_per_s.value, 4.0);
  EXPECT_DOUBLE_EQ(m12->dark.variance_at_zero_dn2.value, 4.0 + 1.0 / 12);
  EXPECT_DOUBLE_EQ(m12->dark.dark_shot_dn2_per_s.value, 1.6);
  EXPECT_DOUBLE_EQ(m12->saturation_dn.value, 16 + 0.99 * 4000);
  // σ²(μ) = μ/K + σ²_dark: 1000 DN above dark at t = 0.
  EXPECT_NEAR(m12->variance_dn2(1000), 400 + 4 + 1.0 / 12, 1e-9);
  // Mono16 carries the 12 bits MSB-aligned: 16 × the DN, K / 16, a quantisation step of 16.
  auto m16 = nominal_sensor_calibration(n, gonio::PixelFormat::kMono16, 0, 16);
  ASSERT_TRUE(m16);
  EXPECT_DOUBLE_EQ(m16->conversion_gain_e_per_dn.value, 2.5 / 16);
  EXPECT_DOUBLE_EQ(m16->dark.offset_dn.value, 256);
  EXPECT_DOUBLE_EQ(m16->dark.variance_at_zero_dn2.value, 32.0 * 32.0 + 256.0 / 12);
  EXPECT_DOUBLE_EQ(m16->saturation_dn.value, 16 * (16 + 0.99 * 4000));
  // 6 dB of gain halves K (10^(−6/20) = 0.501); the well then ends above the ADC's top.
  auto gain = nominal_sensor_calibration(n, gonio::PixelFormat::kMono12, 6, 16);
  ASSERT_TRUE(gain);
  EXPECT_NEAR(gain->conversion_gain_e_per_dn.value, 2.5 * std::pow(10, -0.3), 1e-12);
  EXPECT_DOUBLE_EQ(gain->saturation_dn.value, 4095);
  auto m8 = nominal_sensor_calibration(n, gonio::PixelFormat::kMono8, 0, 16);
  ASSERT_TRUE(m8);
  EXPECT_DOUBLE_EQ(m8->conversion_gain_e_per_dn.value, 40);
  EXPECT_DOUBLE_EQ(m8->dark.offset_dn.value, 1);
  // And the bracket planner takes it (an empty calibration it refuses).
  EXPECT_TRUE(calibration::BracketPlanner::create(*m12, {}));
  EXPECT_FALSE(calibration::BracketPlanner::create(calibration::SensorCalibration{}, {}));
  NominalSensor bad;
  bad.full_well_e = -1;
  auto refused = nominal_sensor_calibration(bad, gonio::PixelFormat::kMono12, 0, 16);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message, "sensor datasheet: full_well_e = -1: must be > 0");
}

TEST(EngineOptions, ValidateNamesTheFieldAndTheBound) {
  EngineOptions o;
  EXPECT_NE(o.validate().error().message.find("state_dir is empty"), std::string::npos);
  o.state_dir = "/tmp/x";
  EXPECT_TRUE(o.validate());
  o.target_attempts = 0;
  EXPECT_EQ(o.validate().error().message, "engine: target_attempts = 0: must be within 1 … 100");
  o.target_attempts = 3;
  o.suspenders.monitor_min_a = 2e-3;
  o.suspenders.monitor_max_a = 1e-3;
  EXPECT_EQ(o.validate().error().message,
            "engine: suspenders.monitor_min_a = 0.002 A must be below monitor_max_a = 0.001 A");
  o.suspenders.monitor_max_a.reset();
  EXPECT_TRUE(o.validate());
  o.pipeline.bin_px = 0;
  EXPECT_FALSE(o.validate());
}

TEST(RunContext, NextTargetRetriesFailedOnesAndTheEtaFollowsThePace) {
  RunContext r;
  r.max_attempts = 3;
  for (int i = 0; i < 4; ++i) {
    store::TargetInfo t;
    t.index = i;
    r.targets.push_back(t);
    r.planned_s.push_back(10.0 * (i + 1));
  }
  r.default_pace = 0.05;  // time scale 20
  EXPECT_EQ(r.next_target(), 0);
  EXPECT_DOUBLE_EQ(r.eta_s(), 100 * 0.05);
  r.targets[0].state = store::TargetState::kDone;
  r.targets[0].attempts = 1;
  r.wall_done_s = 2;  // 10 planned seconds took 2 s: pace 0.2
  r.planned_done_s = 10;
  r.targets[1].state = store::TargetState::kFailed;
  r.targets[1].attempts = 1;
  EXPECT_EQ(r.next_target(), 1);  // a retry comes first
  EXPECT_DOUBLE_EQ(r.eta_s(), 90 * 0.2);
  r.targets[1].attempts = 3;  // given up
  EXPECT_EQ(r.next_target(), 2);
  EXPECT_DOUBLE_EQ(r.eta_s(), 70 * 0.2);
  EXPECT_EQ(r.done(), 1);
  EXPECT_EQ(r.failed(), 1);
  r.targets[2].state = r.targets[3].state = store::TargetState::kDone;
  EXPECT_FALSE(r.next_target());
  EXPECT_DOUBLE_EQ(r.eta_s(), 0);
}

}  // namespace
}  // namespace gonio::engine
