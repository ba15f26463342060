// The gantry calibration: on exact synthetic corners it recovers the chain to rounding and
// names the parameters of a rank-deficient fit; on the simulated instrument with 0.3° zero
// offsets, 0.1° axis tilts, a 0.2 mm sample height error (and a few axis offsets and a
// camera mount error) built in, the whole geometric calibration (intrinsics, gantry, mirror
// scan) recovers every angle within 0.02°, the height within 0.02 mm, and ω_i, ω_o at random
// poses and sample points within 0.02°.
#include "gonio/calibration/gantry_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "geometric_rig.h"

namespace gonio::calibration {
namespace {

using testing::GeometricRig;

constexpr double kDeg = 180 / std::numbers::pi;

// The build errors of the issue: 0.3° on every zero, 0.1° on every axis tilt, 0.2 mm of
// sample height; and axes that miss the common point by 0.1 … 0.2 mm, a camera mounted
// 0.1° off.
GantryParameters issue_truth() {
  GantryParameters p = testing::issue_errors();
  p[kTiltAxisPointX] = 0.2e-3;
  p[kTiltAxisPointZ] = -0.15e-3;
  p[kAzimuthAxisPointX] = 0.1e-3;
  p[kAzimuthAxisPointY] = -0.1e-3;
  p[kCameraPan] = 0.1;
  p[kCameraTilt] = -0.1;
  p[kCameraRoll] = 0.1;
  return p;
}

sim::SceneOptions scene_of(const GantryParameters& p) {
  sim::SceneOptions o;
  o.errors = testing::to_chain_errors(p);
  return o;
}

// Exact corner images through the model.
std::vector<GantryObservation> synthetic(const GantryParameters& truth,
                                         const CameraIntrinsics& camera) {
  const ChessboardSpec spec;
  std::vector<GantryObservation> out;
  for (const Joints& j : board_poses()) {
    GantryObservation o{j, {}};
    o.view.label = "synthetic";
    const GantryPose g = gantry_pose(truth, j);
    for (int b = 0; b < spec.corners_y(); ++b) {
      for (int a = 0; a < spec.corners_x(); ++a) {
        const Vec3d p = spec.corner(a, b);
        const Vec3d x =
            g.camera_to_lab.transposed() * (g.sample_origin + g.sample_to_lab * p - g.camera);
        const double xc[3] = {x.x, x.y, x.z};
        double u = 0, v = 0;
        camera.project(xc, u, v);
        o.view.board_points.push_back(p);
        o.view.image_points.push_back({u, v});
      }
    }
    out.push_back(std::move(o));
  }
  return out;
}

// Largest angle between the directions ω_i and ω_o of two chains at random poses and
// sample points, degrees.
double direction_error_deg(const GantryParameters& a, const GantryParameters& b, int n) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> det(-60, 60), gap(15, 100), tilt(-60, 60), az(-180, 180),
      xy(-0.02, 0.02);
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    const double d = det(rng);
    const Joints j{std::min(170.0, d + gap(rng)), d, tilt(rng), az(rng)};
    const Vec3d p{xy(rng), xy(rng), 0};
    const GantryPose ga = gantry_pose(a, j), gb = gantry_pose(b, j);
    const auto dirs = [&](const GantryPose& g, Vec3d& wi, Vec3d& wo) {
      const Vec3d point = g.sample_origin + g.sample_to_lab * p;
      wi = gonio::normalized(g.sample_to_lab.transposed() * (g.light - point));
      wo = gonio::normalized(g.sample_to_lab.transposed() * (g.camera - point));
    };
    Vec3d wia, woa, wib, wob;
    dirs(ga, wia, woa);
    dirs(gb, wib, wob);
    worst = std::max(worst, std::acos(std::min(1.0, dot(wia, wib))) * kDeg);
    worst = std::max(worst, std::acos(std::min(1.0, dot(woa, wob))) * kDeg);
  }
  return worst;
}

void print_parameters(const GeometricCalibration& c, const GantryParameters& truth) {
  std::printf("%-26s %14s %12s %14s %10s\n", "parameter", "recovered", "stderr", "truth (gauge)",
              "error");
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    const bool metres = std::string_view(kGantryParameterNames[i]).ends_with("_m");
    const double s = metres ? 1e3 : 1;  // print millimetres
    std::printf("%-26s %14.5f %12.5f %14.5f %10.5f %s%s\n",
                std::string(kGantryParameterNames[i]).c_str(), c.gantry[i] * s, c.stderr_[i] * s,
                truth[i] * s, (c.gantry[i] - truth[i]) * s, metres ? "mm" : "°",
                c.calibrated[i] ? "" : "  (held)");
  }
}

TEST(GantryCalibration, ExactCornersGiveTheChainInTheGauge) {
  const GantryParameters truth = issue_truth();
  double residual = 1;
  const GantryParameters in_gauge = to_gauge(truth, &residual);
  std::printf("to_gauge: largest position difference %.3g m\n", residual);
  EXPECT_LT(residual, 1e-8);
  for (GantryParameter k : kGaugeParameters)
    EXPECT_EQ(in_gauge[k], 0);
  // The gauge changes no direction.
  EXPECT_LT(direction_error_deg(truth, in_gauge, 200), 1e-5);

  auto fit = calibrate_gantry(synthetic(truth, CameraIntrinsics::reference()),
                              CameraIntrinsics::reference());
  ASSERT_TRUE(fit) << fit.error().message;
  std::printf("%s\nrms %.2e px over %d corners\n", fit->solver_report.c_str(), fit->rms_px,
              fit->corners);
  EXPECT_LT(fit->rms_px, 1e-4);
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    if (!fit->fitted[i]) continue;
    const bool metres = std::string_view(kGantryParameterNames[i]).ends_with("_m");
    EXPECT_NEAR(fit->params[i], in_gauge[i], metres ? 1e-8 : 1e-5) << kGantryParameterNames[i];
  }
}

TEST(GantryCalibration, AGaugeDirectionIsARankDeficiencyNamingItsParameters) {
  const GantryParameters truth = issue_truth();
  GantryCalibrationOptions o;
  o.fit[kDetectorAxisTiltY] = true;  // rotating the lab about Y changes no image
  auto fit = calibrate_gantry(synthetic(truth, CameraIntrinsics::reference()),
                              CameraIntrinsics::reference(), o);
  ASSERT_FALSE(fit);
  const std::string& m = fit.error().message;
  EXPECT_NE(m.find("rank-deficient"), std::string::npos) << m;
  EXPECT_NE(m.find("tilt_zero_deg"), std::string::npos) << m;
  EXPECT_NE(m.find("detector_axis_tilt_y_deg"), std::string::npos) << m;
  // And no views is an error, not a crash.
  EXPECT_FALSE(calibrate_gantry({}, CameraIntrinsics::reference()));
}

TEST(GantryCalibration, RecoversTheSimulatedInstrumentWithinTheIssuesBounds) {
  const GantryParameters truth = issue_truth();
  sim::SceneOptions scene = scene_of(truth);
  scene.optics.k1 = -0.1;  // a lens with some distortion, as a real one has
  scene.optics.k2 = 0.2;
  const GeometricCalibrationInput input = testing::simulated_calibration_input(scene);
  std::printf("%zu intrinsics views, %zu board views, %zu highlights\n",
              input.intrinsics_views.size(), input.board.size(), input.mirror.size());
  ASSERT_GE(input.mirror.size(), 16u);

  auto c = calibrate_geometry(input);
  ASSERT_TRUE(c) << c.error().message;
  std::printf("intrinsics rms %.4f px, gantry reprojection rms %.4f px, mirror rms %.4f px\n",
              c->intrinsics_rms_px, c->reprojection_rms_px, c->mirror_rms_px);
  std::printf("fx %.3f ± %.3f, cx %.3f ± %.3f, cy %.3f ± %.3f, k1 %.4f ± %.4f\n", c->intrinsics.fx,
              c->intrinsics_stddev[0], c->intrinsics.cx, c->intrinsics_stddev[2], c->intrinsics.cy,
              c->intrinsics_stddev[3], c->intrinsics.k1, c->intrinsics_stddev[4]);
  const GantryParameters in_gauge = to_gauge(truth);
  print_parameters(*c, in_gauge);
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    if (!c->calibrated[i]) continue;
    const std::string_view name = kGantryParameterNames[i];
    const double err = c->gantry[i] - in_gauge[i];
    if (name.ends_with("_deg")) {
      EXPECT_LT(std::abs(err), 0.02) << name;
    } else if (i == kSampleHeight) {
      EXPECT_LT(std::abs(err), 0.02e-3) << name;
    } else {
      EXPECT_LT(std::abs(err), 0.1e-3) << name;  // axis points and the camera's distance
    }
    EXPECT_GT(c->stderr_[i], 0) << name;
  }
  const double worst = direction_error_deg(c->gantry, truth, 2000);
  const double nominal = direction_error_deg(GantryParameters::nominal(), truth, 2000);
  std::printf(
      "ω_i, ω_o at 2000 random poses and sample points: largest error %.4f° "
      "(the nominal model's: %.4f°)\n",
      worst, nominal);
  EXPECT_LT(worst, 0.02);
  EXPECT_GT(nominal, 0.2);  // the errors matter
}

}  // namespace
}  // namespace gonio::calibration
