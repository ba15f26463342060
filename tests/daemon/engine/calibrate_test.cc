// The whole calibration through the engine's operator waits (label slow: the procedure alone
// takes about 30 s): calibrate() asks for each mount, an "operator" thread answers each
// request by changing gonio-sim's mounted material over its control socket and continuing;
// the set is saved where the daemon keeps it and loaded for new runs; a run then measures the
// Lambertian sample with it. gonio-sim's white standard has R = 0.95 and the request states
// its certificate (as POST /calibrate's white_standard does): the sample's albedo is right,
// and the certificate is in the calibration and the run's provenance.
// (white_certificate_sim_test shows the albedo 4 % off without the certificate.)
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "engine_fixture.h"
#include "gonio/calibration/calibration_set.h"

namespace gonio::engine {
namespace {

using namespace testing;

TEST(EngineCalibrate, CalibratesThroughOperatorWaitsAndRunsWithTheResult) {
  // gonio-sim mounts the large board only, and a standard of R = 0.95.
  EngineSim rig(std::string("[sim.camera]\nwhite_reflectance = 0.95\n") +
                gonio::testing::kLargeBoardToml);
  EngineOptions o = rig.options();
  o.calibration_procedure.geometric.board = o.calibration_procedure.geometric.large_board;
  auto engine = rig.open(o);
  ASSERT_NE(engine, nullptr);
  ASSERT_TRUE(EngineSim::wait_idle_homed(*engine));
  const std::uint64_t before = engine->events().last_seq();
  CalibrateRequest calibrate;
  calibrate.white_standard.emplace();
  calibrate.white_standard->reflectance_factor = 0.95;
  calibrate.white_standard->reflectance_factor_sigma = 0.0025;
  calibrate.white_standard->serial = "SIM-95";
  calibrate.white_standard->certificate_date = "2026-11-30";
  CalibrateRequest bad = calibrate;
  bad.white_standard->certificate_date = "2026-11-31";
  EXPECT_FALSE(engine->calibrate(bad));  // refused before anything moves
  ASSERT_TRUE(engine->calibrate(calibrate));
  std::vector<std::string> asked;
  const auto t0 = std::chrono::steady_clock::now();
  // The operator: each request answered by mounting what it asks for.
  for (;;) {
    const auto request = wait_event(
        *engine, "operator", before,
        [&](const Event& e) {
          return e.data.contains("what") &&
                 std::find(asked.begin(), asked.end(), e.data["id"].get<std::string>()) ==
                     asked.end();
        },
        300s);
    if (!request) break;
    const std::string what = request->data["what"];
    asked.push_back(request->data["id"]);
    // The request names the board the procedure was configured with.
    if (what == "mount:chessboard" || what == "mount:large_chessboard") {
      EXPECT_NE(request->message.find("15 × 12 squares of 5 mm"), std::string::npos)
          << request->message;
    }
    const std::string material = what == "mount:mirror"           ? "mirror"
                                 : what == "mount:white_standard" ? "white"
                                 : what == "mount:sample"         ? "sample"
                                                                  : "target";
    ASSERT_EQ(rig.sim().control("camera material " + material).rfind("ok", 0), 0u);
    ASSERT_TRUE(engine->continue_(request->data["id"]));
    std::printf("%s answered after %.1f s\n", what.c_str(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (what == "mount:sample") break;
  }
  EXPECT_EQ(asked.size(), 5u);
  ASSERT_TRUE(gonio::testing::wait_until(
      [&] { return engine->status().state == EngineState::kIdle; }, 300s, 10ms));
  const std::string id = engine->status().calibration_id;
  ASSERT_EQ(id.substr(0, 7), "sha256:") << "not calibrated";
  EXPECT_TRUE(std::filesystem::exists(rig.calibration_path()));
  std::printf("calibrated in %.1f s: %s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              id.c_str());

  auto saved = calibration::CalibrationSet::load(rig.calibration_path());
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_EQ(saved->white.reflectance_factor, 0.95);
  EXPECT_EQ(saved->white.reflectance_factor_sigma, 0.0025);
  EXPECT_EQ(saved->white.serial, "SIM-95");
  EXPECT_EQ(saved->white.certificate_date, "2026-11-30");

  auto run = engine->submit(request(grid_plan("after-calibration", 20), "c.toml"));
  ASSERT_TRUE(run) << run.error().message;
  ASSERT_TRUE(run_ends_as(*engine, run->run));
  store::Store s = open_reader(*engine);
  EXPECT_EQ(s.run(run->run)->calibration_id, id);
  EXPECT_EQ(s.run(run->run)->provenance.white_standard, calibrate.white_standard->describe());
  for (int t = 0; t < run->targets; ++t) {
    const auto good = good_samples(s, run->run, t);
    ASSERT_FALSE(good.empty());
    double sum = 0;
    const double rel_sys =
        std::hypot(0.0025 / 0.95, saved->white.constant_sigma / saved->white.constant);
    for (const auto& r : good) {
      sum += r.brdf;
      EXPECT_NEAR(r.sigma_sys / r.brdf, rel_sys, 1e-9);  // the certificate's uncertainty in it
    }
    const double ratio = sum / double(good.size()) / kLambertFr;
    std::printf("target %d: mean f_r / (ρ/π) = %.4f over %zu samples\n", t, ratio, good.size());
    EXPECT_NEAR(ratio, 1, 0.01);
  }
}

}  // namespace
}  // namespace gonio::engine
