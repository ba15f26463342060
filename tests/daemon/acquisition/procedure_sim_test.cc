// The whole calibration over real transports: gonio-sim with the issue's build errors (0.3°
// zero offsets on all four joints, 0.1° on every axis tilt, 0.2 mm of sample height) serves
// the gantry (Modbus, Zaber), the light source (SCPI) and the camera (USB3 Vision);
// calibrate_instrument() runs the geometric, sensor and white-reference procedures, the
// holder's content changed over gonio-sim's control socket; the set is saved and loaded
// back for a run; then the default sample (Lambertian, ρ = 0.5) is measured at four poses
// through capture_bracket, merge_hdr and the Pipeline, and every complete unflagged patch
// must be within 0.5 % of 0.5/π. The fitted chain is compared with the truth in the gauge.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include "chain_truth.h"
#include "gonio/calibration/calibration_set.h"
#include "gonio/acquisition/procedure.h"
#include "gonio/instrument/instrument.h"
#include "sim_instrument.h"

namespace gonio::acquisition {
namespace {

using namespace gonio::calibration;  // the procedures are tested in the calibration's terms

GantryParameters truth() {
  return calibration::testing::issue_errors();
}

// The poses the sample is measured at, θ_i and θ_o at most 60°.
const kinematics::DirectionPair kSamplePoses[] = {
    {{0, 0}, {45, 180}}, {{30, 0}, {40, 180}}, {{60, 0}, {20, 180}}, {{35, 30}, {50, 200}}};

// gonio-sim with the build errors, the instrument opened over its transports and homed, the
// lamp on and the shutter open; the holder's content changed over the control socket.
class ProcedureOnGonioSim : public ::testing::Test {
 protected:
  ProcedureOnGonioSim()
      // One chessboard, the large one, for both board steps; the issue's build errors
      // (chain_truth.h).
      : sim_("ref4-procedure.toml",
             {.replace = {},
              .append =
                  gonio::testing::kLargeBoardToml + calibration::testing::sim_errors_toml(truth())},
             "20") {}

  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(sim_.open());
    camera_ = &sim_.camera();
    light_ = &sim_.light();
    devices_.emplace(InstrumentDevices{sim_.gantry(), *light_, *camera_});
  }

  // Mounts over gonio-sim's control socket (its one chessboard serves both board steps).
  Result<void> mount(Mount m) {
    requests_.push_back(m);
    const char* what = m == Mount::kMirror          ? "mirror"
                       : m == Mount::kWhiteStandard ? "white"
                       : m == Mount::kSample        ? "sample"
                                                    : "target";
    const std::string reply = sim_.process().control(std::string("camera material ") + what);
    if (reply.rfind("ok", 0) != 0) {
      return make_error(ErrorCode::kIo, "gonio-sim: camera material {}: {}", what, reply);
    }
    return {};
  }
  MountRequest mounter() {
    return [this](Mount m) { return mount(m); };
  }

  gonio::testing::TempDir scratch_;
  gonio::testing::SimInstrument sim_;
  drivers::Camera* camera_ = nullptr;
  drivers::LightSource* light_ = nullptr;
  std::optional<InstrumentDevices> devices_;
  std::vector<Mount> requests_;
};

TEST_F(ProcedureOnGonioSim, AFailingStepRestoresTheShutterLampAndCamera) {
  // The lamp off: the dark series works, the photon-transfer pilot finds no signal.
  ASSERT_TRUE(light_->set_lamp(false));
  ASSERT_TRUE(light_->set_power_percent(37));
  const gonio::Roi before{320, 256, 640, 512};
  ASSERT_TRUE(camera_->set_roi(before));
  ASSERT_TRUE(camera_->set_exposure_us(5000));
  auto sensor = run_sensor_calibration(*devices_, mounter(), {});
  ASSERT_FALSE(sensor);
  const std::string& m = sensor.error().message;
  std::printf("%s\n", m.c_str());
  EXPECT_NE(m.find("sensor calibration: photon transfer: the white standard at α_L = 0°, "
                   "α_D = -45°"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("has no signal"), std::string::npos) << m;
  EXPECT_EQ(light_->shutter_open().value_or(false), true);  // closed for the dark series
  EXPECT_NEAR(light_->power_percent().value_or(0), 37, 1e-9);
  EXPECT_EQ(camera_->roi().value_or(gonio::Roi{}), before);
  EXPECT_NEAR(camera_->exposure_us().value_or(0), 5000, 2);
  EXPECT_EQ(requests_, std::vector<Mount>{Mount::kWhiteStandard});
  // And a mount that fails is an error naming it, before anything moves.
  auto refused = calibrate_instrument(*devices_,
                                      [](Mount what) -> Result<void> {
                                        return make_error(ErrorCode::kNotReady,
                                                          "operator declined {}", to_string(what));
                                      },
                                      {});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find(
                "geometric calibration: mounting the large chessboard: operator declined"),
            std::string::npos)
      << refused.error().message;
}

TEST_F(ProcedureOnGonioSim, CalibratesTheSimulatedInstrumentAndMeasuresTheSample) {
  const auto start = std::chrono::steady_clock::now();
  InstrumentCalibrationOptions options;
  options.instrument_name = sim_.config().instrument;
  options.instrument_config_hash = "procedure-test";
  // gonio-sim mounts one chessboard, the large one, for both board steps; the gantry step
  // keeps the poses where all of it is in the frame.
  options.geometric.board = options.geometric.large_board;
  options.log = [](std::string_view line) { std::printf("%.*s\n", int(line.size()), line.data()); };
  // The configuration's camera timeout (60 s here): gonio-sim renders a full frame in over a
  // second in the sanitiser build, two tests beside it.
  options.capture.frame_timeout = sim_.config().camera->timeout;
  auto set = calibrate_instrument(*devices_, mounter(), options);
  ASSERT_TRUE(set) << set.error().message;
  const std::vector<Mount> expected_mounts = {Mount::kLargeChessboard, Mount::kChessboard,
                                              Mount::kMirror, Mount::kWhiteStandard,
                                              Mount::kSample};
  EXPECT_EQ(requests_, expected_mounts);
  // The procedure left the shutter open, as it found it, and the lamp at full power.
  EXPECT_EQ(light_->shutter_open().value_or(false), true);
  EXPECT_NEAR(light_->power_percent().value_or(0), 100, 1e-9);

  // The sensor as gonio-sim's is (docs/radiometry.md): 2.5 e⁻/DN, 2 DN read noise, black 16.
  const SensorCalibration& sensor = set->sensor();
  EXPECT_NEAR(sensor.conversion_gain_e_per_dn.value, 2.5, 0.1);
  EXPECT_NEAR(sensor.read_noise_dn.value, 2.0, 0.15);
  EXPECT_NEAR(sensor.dark.offset_dn.value, 16, 0.1);
  EXPECT_NEAR(sensor.prnu_rms.value, 0.005, 0.0015);

  // The chain against the truth in the calibration's gauge.
  const GantryParameters in_gauge = to_gauge(truth());
  std::printf("%-26s %12s %10s %12s %10s\n", "parameter", "fitted", "stderr", "truth", "error");
  double worst_deg = 0;
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    if (!set->gantry_calibrated[i]) continue;
    const std::string_view name = kGantryParameterNames[i];
    const bool metres = name.ends_with("_m");
    const double s = metres ? 1e3 : 1;
    const double err = set->gantry[i] - in_gauge[i];
    std::printf("%-26s %12.5f %10.5f %12.5f %10.5f %s\n", std::string(name).c_str(),
                set->gantry[i] * s, set->gantry_stderr[i] * s, in_gauge[i] * s, err * s,
                metres ? "mm" : "°");
    if (!metres) {
      EXPECT_LT(std::abs(err), 0.02) << name;
      worst_deg = std::max(worst_deg, std::abs(err));
    } else if (i == kSampleHeight) {
      EXPECT_LT(std::abs(err), 0.02e-3) << name;
    } else {
      EXPECT_LT(std::abs(err), 0.1e-3) << name;  // axis points and the camera's distance
    }
  }
  std::printf("largest angle error %.4f°\n", worst_deg);

  // Saved, and loaded back as a run does.
  const std::string path = scratch_.file("cal.json");
  ASSERT_TRUE(set->save(path));
  RunCalibrationOptions run_options;
  run_options.instrument_name = sim_.config().instrument;
  run_options.instrument_config_hash = "procedure-test";
  auto run = load_for_run(path, run_options);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_FALSE(run->uncalibrated);
  EXPECT_EQ(run->id, set->id);
  EXPECT_EQ(run->calibration.prnu_rms, sensor.prnu_rms.value);

  // The sample, through the loaded calibration.
  auto pipeline = Pipeline::create(run->calibration);
  ASSERT_TRUE(pipeline) << pipeline.error().message;
  auto planner = BracketPlanner::create(run->sensor, {});
  ASSERT_TRUE(planner) << planner.error().message;
  const double expected = 0.5 / std::numbers::pi;
  const int bin = pipeline->options().bin_px;
  int complete = 0;
  double worst = 0;
  for (const kinematics::DirectionPair& pair : kSamplePoses) {
    auto moved = sim_.gantry().move_to(pair);
    ASSERT_TRUE(moved) << moved.error().message;
    const Joints joints = moved->final_position;
    auto limits = camera_->roi_limits();
    ASSERT_TRUE(limits) << limits.error().message;
    auto roi = sample_roi(*pipeline, joints, *limits);
    ASSERT_TRUE(roi) << roi.error().message;
    ASSERT_TRUE(camera_->set_roi(*roi));
    auto mask = pipeline->sample_mask(*roi, joints);
    ASSERT_TRUE(mask) << mask.error().message;
    auto bracket = capture_bracket(*camera_, monitor_of(*light_), *planner, *mask, options.capture);
    ASSERT_TRUE(bracket) << bracket.error().message;
    EXPECT_EQ(bracket->final_step.state, BracketState::kComplete) << bracket->final_step.reason;
    auto merged = merge_hdr(bracket->exposures, run->sensor);
    ASSERT_TRUE(merged) << merged.error().message;
    auto patches = pipeline->process(*merged, joints);
    ASSERT_TRUE(patches) << patches.error().message;
    int here = 0;
    double worst_here = 0;
    for (const PatchSample& p : *patches) {
      if (p.flags != 0 || p.pixels != bin * bin) continue;
      ++here;
      worst_here = std::max(worst_here, std::abs(p.brdf / expected - 1));
    }
    std::printf(
        "θ_i %g° φ_i %g°, θ_o %g° φ_o %g°: %zu exposures, %d complete unflagged "
        "patches, worst |f_r/(ρ/π) − 1| = %.5f\n",
        pair.in.theta_deg, pair.in.phi_deg, pair.out.theta_deg, pair.out.phi_deg,
        bracket->exposures.size(), here, worst_here);
    EXPECT_GT(here, 100);
    complete += here;
    worst = std::max(worst, worst_here);
  }
  std::printf("%d patches, worst %.5f; total %.1f s\n", complete, worst,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  EXPECT_LT(worst, 0.005);
}

}  // namespace
}  // namespace gonio::acquisition
