// The simulated camera's scene: geometry against kinematics and an independent ray
// computation, radiometry against E = I cos θ_i / r² and the scale of docs/reference.md §1.6,
// reciprocity, the surround, the build-error parameters and the render's determinism.
#include "gonio/sim/camera_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/merl.h"
#include "gonio/kinematics/ref4_geometry.h"
#include "gonio/sim/sensor_model.h"
// The [sim.camera] parser is internal to gonio::sim; its tests live with the scene's.
#include "../../sim/src/camera_sim_options.h"

namespace gonio::sim {
namespace {

using kinematics::Ref4Geometry;
using kinematics::rotation_z_deg;

constexpr double kPi = std::numbers::pi;
// Image scale of the reference camera: f / p in pixels per unit tangent.
constexpr double kPixelsPerTangent = 25e-3 / 4.8e-6;

Material lambert(double rho) {
  return *Material::lambertian(rho);
}

CameraScene make_scene(const SceneOptions& options = {}, Material m = lambert(0.5)) {
  auto scene = CameraScene::create(options, std::move(m));
  EXPECT_TRUE(scene) << scene.error().message;
  return std::move(*scene);
}

void expect_near(const Vec3d& a, const Vec3d& b, double tol, const char* what) {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

Vec3d arm(double distance, double angle_deg) {
  const double a = angle_deg * kPi / 180;
  return {distance * std::cos(a), distance * std::sin(a), 0};
}

// Image coordinates of a lab point for an ideal camera at distance d on arm α looking at the
// origin with lab Z up, computed from a look-at basis rather than the scene's transforms.
void look_at_project(double d, double alpha_deg, const Vec3d& point, double& u, double& v) {
  const Vec3d c = arm(d, alpha_deg);
  const Vec3d forward = gonio::normalized(-c);
  const Vec3d right = gonio::normalized(cross(forward, Vec3d{0, 0, 1}));
  const Vec3d down = cross(forward, right);
  const Vec3d rel = point - c;
  u = 640 + kPixelsPerTangent * dot(rel, right) / dot(rel, forward);
  v = 512 + kPixelsPerTangent * dot(rel, down) / dot(rel, forward);
}

TEST(CameraScene, ChainWithoutErrorsIsRef4Exactly) {
  const CameraScene scene = make_scene();
  const Ref4Geometry geometry;
  for (const Joints j : {Joints{0, 0, 0, 0}, Joints{30, -20, 10, 25}, Joints{75, 5, -60, 200}}) {
    const ScenePose p = scene.pose(j);
    const Mat3 r = geometry.sample_to_lab(j);
    for (std::size_t a = 0; a < 3; ++a) {
      for (std::size_t b = 0; b < 3; ++b)
        EXPECT_EQ(p.sample_to_lab(a, b), r(a, b));
    }
    expect_near(p.sample_origin, {0, 0, 0}, 0, "origin");
    expect_near(p.light, geometry.light_position(j), 1e-15, "light");
    expect_near(p.camera, geometry.camera_position(j), 1e-15, "camera");
  }
}

TEST(CameraScene, PrincipalRaySeesTheSampleCentreWithKinematicsDirections) {
  const CameraScene scene = make_scene();
  const Ref4Geometry geometry;
  const kinematics::DirectionPair pairs[] = {
      {{0, 0}, {45, 180}}, {{30, 0}, {30, 180}}, {{60, 120}, {20, 300}}, {{80, 10}, {70, 100}}};
  for (const auto& pair : pairs) {
    const auto joints = geometry.inverse(pair, 0);
    ASSERT_TRUE(joints) << joints.error().message;
    const ScenePose pose = scene.pose(*joints);
    const PixelSample s = scene.trace(pose, {}, 640, 512);
    ASSERT_EQ(s.hit, SurfaceHit::kSample);
    expect_near(s.point_sample, {0, 0, 0}, 1e-14, "point");
    expect_near(s.wi, kinematics::to_vector(pair.in), 1e-12, "wi");
    expect_near(s.wo, kinematics::to_vector(pair.out), 1e-12, "wo");
  }
}

TEST(CameraScene, PixelDirectionsAgreeWithAnIndependentRayComputation) {
  const CameraScene scene = make_scene();
  const Ref4Geometry geometry;
  const Joints j{35, -25, 20, 40};
  const ScenePose pose = scene.pose(j);
  const Mat3 r = geometry.sample_to_lab(j);
  const Vec3d n = r.column(2);
  const Vec3d c = geometry.camera_position(j);
  const Vec3d forward = gonio::normalized(-c);
  const Vec3d right = gonio::normalized(cross(forward, Vec3d{0, 0, 1}));
  const Vec3d down = cross(forward, right);
  int checked = 0;
  for (const double u : {3.5, 200.5, 640.5, 1000.5, 1279.5}) {
    for (const double v : {0.5, 300.5, 512.0, 1023.5}) {
      const Vec3d d = forward + ((u - 640) / kPixelsPerTangent) * right +
                     ((v - 512) / kPixelsPerTangent) * down;
      const Vec3d hit = c + (-dot(c, n) / dot(d, n)) * d;
      const Vec3d p = r.transposed() * hit;
      const PixelSample s = scene.trace(pose, {}, u, v);
      if (s.hit == SurfaceHit::kNothing) continue;
      ++checked;
      expect_near(s.point_sample, {p.x, p.y, 0}, 1e-12, "point");
      EXPECT_NEAR(p.z, 0, 1e-15);
      const auto dirs = geometry.directions_at(j, {p.x, p.y, 0});
      expect_near(s.wi, kinematics::to_vector(dirs.in), 1e-12, "wi");
      expect_near(s.wo, kinematics::to_vector(dirs.out), 1e-12, "wo");
    }
  }
  EXPECT_GE(checked, 18);  // the corners at this pose still see the velvet
}

TEST(CameraScene, LambertianRadianceIsRhoOverPiTimesIrradianceAtEveryPixel) {
  const double rho = 0.37;
  const CameraScene scene = make_scene({}, lambert(rho));
  const Joints j{30, -20, 10, 25};
  const BinnedRoi roi{512, 384, 256, 256, 1};
  const auto image = scene.render(j, {}, roi, 2);
  ASSERT_TRUE(image) << image.error().message;
  const ScenePose pose = scene.pose(j);
  const Vec3d light = arm(0.60, 30);
  const Vec3d n = Ref4Geometry().sample_to_lab(j).column(2);
  const double k = CameraScene::axial_responsivity(CameraOptics{}, 0.45);
  const double intensity = CameraScene::reference_intensity_w_per_sr();
  double min_e = 1e300;
  double max_e = 0;
  for (int y = 0; y < roi.height; ++y) {
    for (int x = 0; x < roi.width; ++x) {
      const double u = roi.offset_x + x + 0.5;
      const double v = roi.offset_y + y + 0.5;
      const PixelSample s = scene.trace(pose, {}, u, v);
      ASSERT_EQ(s.hit, SurfaceHit::kSample);
      const Vec3d to_light = light - s.point_lab;
      const double r = gonio::norm(to_light);
      const double e = intensity * dot(to_light, n) / (r * r * r);
      EXPECT_NEAR(s.irradiance / e, 1, 1e-12);
      EXPECT_NEAR(s.radiance / (rho / kPi * e), 1, 1e-12);
      const double t2 =
          (std::pow(u - 640, 2) + std::pow(v - 512, 2)) / std::pow(kPixelsPerTangent, 2);
      const double expected = k * rho / kPi * e / ((1 + t2) * (1 + t2));
      EXPECT_NEAR(image->at(x, y) / expected, 1, 1e-12);
      min_e = std::min(min_e, e);
      max_e = std::max(max_e, e);
    }
  }
  // The irradiance varies over the ROI (finite distances), so a constant would fail above.
  EXPECT_GT(max_e / min_e, 1.01);
}

TEST(CameraScene, LambertianFrameMatchesRhoOverPiEWithinTheNoise) {
  const double rho = 0.6;
  const CameraScene scene = make_scene({}, lambert(rho));
  auto sensor = SensorModel::create({});
  ASSERT_TRUE(sensor);
  const Joints j{20, -30, 5, 0};
  const BinnedRoi roi{448, 320, 384, 384, 1};
  const auto rates = scene.render(j, {}, roi, 2);
  ASSERT_TRUE(rates);
  ExposureSettings settings;
  settings.exposure_us = 10000;
  const auto frame = sensor->expose(*rates, settings, 7, 2);
  ASSERT_TRUE(frame);
  const double kdn = sensor->electrons_per_dn(0);
  double sum_z = 0;
  double sum_z2 = 0;
  const int n = roi.width * roi.height;
  for (int y = 0; y < roi.height; ++y) {
    for (int x = 0; x < roi.width; ++x) {
      const double mu =
          rates->at(x, y) * 0.01 * sensor->prnu_factor(roi.offset_x + x, roi.offset_y + y) +
          10 * 0.01;
      const double mean_dn = 16 + mu / kdn;
      const double sigma_dn = std::sqrt((mu + 25) / (kdn * kdn) + 1.0 / 12);
      const double z = (frame->value(x, y) - mean_dn) / sigma_dn;
      sum_z += z;
      sum_z2 += z * z;
    }
  }
  const double mean_z = sum_z / n;
  const double var_z = sum_z2 / n - mean_z * mean_z;
  EXPECT_LT(std::abs(mean_z), 5 / std::sqrt(n));
  EXPECT_NEAR(var_z, 1, 5 * std::sqrt(2.0 / n));
}

TEST(CameraScene, WhiteDiffuserAtZeroFortyFiveFillsHalfTheWellIn10ms) {
  const CameraScene scene = make_scene({}, lambert(1.0));
  const ScenePose pose = scene.pose({0, -45, 0, 0});
  const PixelSample centre = scene.trace(pose, {}, 640, 512);
  EXPECT_NEAR(centre.wi.z, 1, 1e-15);
  EXPECT_NEAR(std::acos(centre.wo.z) * 180 / kPi, 45, 1e-12);
  EXPECT_NEAR(centre.electrons_per_s * 0.010, 5000, 1e-9);
  // The four pixels around the principal point, half a pixel off the axis.
  for (const auto& [u, v] :
       {std::pair{639.5, 511.5}, {640.5, 511.5}, {639.5, 512.5}, {640.5, 512.5}}) {
    EXPECT_NEAR(scene.trace(pose, {}, u, v).electrons_per_s * 0.010, 5000, 2.0);
  }
  // Through the sensor without noise and PRNU: 16 + (5000 + 0.1 dark) / 2.5 DN.
  SensorOptions so;
  so.prnu_rms = 0;
  const auto sensor = SensorModel::create(so);
  ASSERT_TRUE(sensor);
  ExposureSettings es;
  es.noise = false;
  EXPECT_EQ(sensor->digitise(centre.electrons_per_s, es, 0, 640, 512), 2016u);
  // The lamp: drift scales the signal, a closed shutter or an off lamp removes it.
  EXPECT_NEAR(scene.trace(pose, {true, true, 0.98}, 640, 512).electrons_per_s,
              0.98 * centre.electrons_per_s, 1e-9);
  EXPECT_EQ(scene.trace(pose, {true, false, 1.0}, 640, 512).electrons_per_s, 0);
  EXPECT_EQ(scene.trace(pose, {false, true, 1.0}, 640, 512).electrons_per_s, 0);
}

TEST(CameraScene, RadianceToIrradianceRatioIsReciprocal) {
  auto model = brdf::make_model("lambert+ggx");
  ASSERT_TRUE(model);
  std::vector<double> params = model->default_parameters();
  auto material = Material::analytic(*model, params);
  ASSERT_TRUE(material) << material.error().message;
  ASSERT_TRUE(material->is_reciprocal());
  SceneOptions options;
  options.light_distance_m = 0.5;  // equal arms: swapping them swaps the positions
  options.camera_distance_m = 0.5;
  const CameraScene scene = make_scene(options, *material);
  const ScenePose a = scene.pose({40, -10, 15, 30});
  const ScenePose b = scene.pose({-10, 40, 15, 30});
  expect_near(a.light, b.camera, 1e-15, "swapped positions");
  const PixelSample ca = scene.trace(a, {}, 640, 512);
  const PixelSample cb = scene.trace(b, {}, 640, 512);
  expect_near(ca.wi, cb.wo, 1e-12, "centre wi/wo");
  EXPECT_NEAR((ca.radiance / ca.irradiance) / (cb.radiance / cb.irradiance), 1, 1e-12);
  for (const Vec3d p : {Vec3d{0.01, -0.02, 0}, Vec3d{-0.024, 0.015, 0}, Vec3d{0.05, 0.06, 0}}) {
    const PixelSample sa = scene.shade_point(a, {}, p);
    const PixelSample sb = scene.shade_point(b, {}, p);
    ASSERT_GT(sa.irradiance, 0);
    expect_near(sa.wi, sb.wo, 1e-12, "wi/wo");
    expect_near(sa.wo, sb.wi, 1e-12, "wo/wi");
    const double ratio_a = sa.radiance / sa.irradiance;
    EXPECT_NEAR(ratio_a / (sb.radiance / sb.irradiance), 1, 1e-12);
    EXPECT_NEAR(ratio_a, sa.hit == SurfaceHit::kSample ? material->eval(sa.wi, sa.wo) : 0.01 / kPi,
                1e-15);
  }
}

TEST(CameraScene, BeyondTheSampleIsVelvetAndBeyondTheVelvetDark) {
  SceneOptions options;
  options.velvet_size_m = 0.10;
  const CameraScene scene = make_scene(options, lambert(0.8));
  const Joints j{20, 0, 0, 0};  // camera on the normal: lab Y = (u − 640) · 0.45 / (f/p)
  const auto image = scene.render(j, {}, BinnedRoi{}, 2);
  ASSERT_TRUE(image);
  const double metres_per_px = 0.45 / kPixelsPerTangent;
  int sample = 0;
  int velvet = 0;
  int dark = 0;
  for (int x = 0; x < 1280; ++x) {
    const double y_lab = std::abs(x + 0.5 - 640) * metres_per_px;
    const SurfaceHit expected = y_lab <= 0.025  ? SurfaceHit::kSample
                                : y_lab <= 0.05 ? SurfaceHit::kVelvet
                                                : SurfaceHit::kNothing;
    EXPECT_EQ(image->hit_at(x, 511), expected) << "column " << x;
    sample += expected == SurfaceHit::kSample;
    velvet += expected == SurfaceHit::kVelvet;
    dark += expected == SurfaceHit::kNothing;
  }
  EXPECT_EQ(sample, 578);
  EXPECT_EQ(velvet, 580);
  EXPECT_EQ(dark, 122);
  // Radiance ratio sample : velvet = 0.8 : 0.01 across the edge (neighbouring pixels).
  EXPECT_NEAR(image->at(929, 511) / image->at(928, 511), 0.01 / 0.8, 1e-4);
  EXPECT_EQ(image->at(1270, 511), 0.0);
  // From behind the sample plane the camera sees nothing at all.
  const auto behind = scene.render({20, 120, 0, 0}, {}, BinnedRoi{0, 0, 320, 256, 4}, 1);
  ASSERT_TRUE(behind);
  for (const double e : behind->electrons_per_s)
    ASSERT_EQ(e, 0.0);
}

TEST(CameraScene, RenderIsIndependentOfThreadsAndBinningAverages) {
  auto model = brdf::make_model("lambert+ggx");
  ASSERT_TRUE(model);
  const CameraScene scene =
      make_scene({}, *Material::analytic(*model, model->default_parameters()));
  const Joints j{25, -15, 10, 60};
  const auto one = scene.render(j, {}, BinnedRoi{0, 0, 320, 256, 4}, 1);
  const auto two = scene.render(j, {}, BinnedRoi{0, 0, 320, 256, 4}, 2);
  ASSERT_TRUE(one && two);
  EXPECT_EQ(one->electrons_per_s, two->electrons_per_s);
  const auto full = scene.render(j, {}, BinnedRoi{600, 500, 8, 8, 1}, 2);
  ASSERT_TRUE(full);
  double mean = 0;
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x)
      mean += full->at(x, y) / 16;
  }
  EXPECT_NEAR(one->at(150, 125) / mean, 1, 1e-12);
}

TEST(CameraScene, MerlTableOfALambertianRendersLikeTheModel) {
  auto lambert_model = brdf::make_model("lambert");
  ASSERT_TRUE(lambert_model);
  const std::vector<double> rho{0.42};
  auto table = brdf::merl_from_model(*lambert_model, rho);
  ASSERT_TRUE(table) << table.error().message;
  auto merl = Material::tabulated(std::make_shared<const brdf::MerlTable>(std::move(*table)), 1);
  ASSERT_TRUE(merl);
  const CameraScene analytic = make_scene({}, lambert(0.42));
  const CameraScene tabulated = make_scene({}, *merl);
  const Joints j{40, -10, 0, 0};
  const ScenePose p = analytic.pose(j);
  for (const double u : {400.5, 640.5, 880.5}) {
    EXPECT_NEAR(
        tabulated.trace(p, {}, u, 512.5).radiance / analytic.trace(p, {}, u, 512.5).radiance, 1,
        1e-12);
  }
}

// The sample column range in one image row: its midpoint.
double sample_midpoint(const RateImage& image, int row) {
  int first = -1;
  int last = -1;
  for (int x = 0; x < image.roi.width; ++x) {
    if (image.hit_at(x, row) != SurfaceHit::kSample) continue;
    if (first < 0) first = x;
    last = x;
  }
  return 0.5 * (first + last + 1);
}

TEST(CameraScene, AxisOffsetAndSampleHeightMoveTheImageAsGeometrySays) {
  const auto check = [](const SceneOptions& options, const Joints& j, const Vec3d& centre_lab,
                        double ideal_camera_alpha) {
    const CameraScene scene = make_scene(options);
    const ScenePose pose = scene.pose(j);
    expect_near(pose.sample_origin, centre_lab, 1e-15, "sample origin");
    double u = 0;
    double v = 0;
    // Where an ideal camera displaced as the error says sees the sample centre.
    look_at_project(options.camera_distance_m, ideal_camera_alpha,
                    centre_lab - options.errors.detector_axis_point, u, v);
    const PixelSample s = scene.trace(pose, {}, u, v);
    expect_near(s.point_sample, {0, 0, 0}, 1e-9, "sample centre");
    // The sample's edges (x_s = ±25 mm lie along lab Y here) bound its columns.
    double u_left = 0;
    double u_right = 0;
    const Vec3d axis = options.errors.detector_axis_point;
    look_at_project(options.camera_distance_m, ideal_camera_alpha,
                    centre_lab + Vec3d{0, -0.025, 0} - axis, u_left, v);
    look_at_project(options.camera_distance_m, ideal_camera_alpha,
                    centre_lab + Vec3d{0, 0.025, 0} - axis, u_right, v);
    const auto image = scene.render(j, {}, BinnedRoi{}, 2);
    EXPECT_TRUE(image);
    if (image) {
      EXPECT_NEAR(sample_midpoint(*image, 511), 0.5 * (u_left + u_right), 1.0);
    }
    return u;
  };
  SceneOptions offset;
  offset.errors.detector_axis_point = {0, 0.002, 0};
  const double u1 = check(offset, {20, 0, 0, 0}, {0, 0, 0}, 0);
  EXPECT_NEAR(u1, 640 - 0.002 * kPixelsPerTangent / 0.45, 1e-9);  // 23.1 px to the left

  SceneOptions height;
  height.errors.sample_height_m = 0.002;
  const double u2 = check(height, {0, -45, 0, 0}, {0.002, 0, 0}, -45);
  EXPECT_NEAR(u2 - 640, 16.4, 0.1);  // 2 mm along the normal, seen at 45° from 0.45 m
}

TEST(CameraScene, HolderAndStageAxisErrorsMoveTheSampleAsTheChainSays) {
  // A tilt axis 3 mm above the common point: the sample centre swings about it.
  SceneOptions options;
  options.errors.tilt_axis_point = {0, 0, 0.003};
  const double tau = 20;
  const CameraScene scene = make_scene(options);
  const ScenePose pose = scene.pose({30, -20, tau, 0});
  const double t = tau * kPi / 180;
  // a + R_y(τ)(0 − a) with a = (0, 0, 3 mm): (−3 mm · sin τ, 0, 3 mm (1 − cos τ)).
  expect_near(pose.sample_origin, {-0.003 * std::sin(t), 0, 0.003 * (1 - std::cos(t))}, 1e-15,
              "tilt axis offset");
  double u = 0;
  double v = 0;
  ASSERT_TRUE(scene.project(pose, pose.sample_origin, u, v));
  double u_ideal = 0;
  double v_ideal = 0;
  look_at_project(0.45, -20, pose.sample_origin, u_ideal, v_ideal);
  EXPECT_NEAR(u, u_ideal, 1e-9);
  EXPECT_NEAR(v, v_ideal, 1e-9);
  EXPECT_GT(std::hypot(u - 640, v - 512), 4.0);  // 1 mm, partly along the view: 4.6 px
  expect_near(scene.trace(pose, {}, u, v).point_sample, {0, 0, 0}, 1e-9, "centre seen there");

  // A stage axis 1 mm off along the holder's x: the sample centre sits on it, M x_H = +Y.
  SceneOptions stage;
  stage.errors.azimuth_axis_point = {0.001, 0, 0};
  expect_near(make_scene(stage).pose({30, -20, 0, 77}).sample_origin, {0, 0.001, 0}, 1e-15,
              "stage axis offset");

  // A stage axis tilted by ε: the normal precesses about it, 2ε off the nominal at ψ = 180°.
  SceneOptions wobble;
  const double eps = 0.2;
  wobble.errors.azimuth_axis_tilt_x_deg = eps;
  const CameraScene w = make_scene(wobble);
  const Ref4Geometry geometry;
  for (const auto& [psi, expected] : {std::pair{0.0, 0.0}, {180.0, 2 * eps}}) {
    const Joints j{30, -20, 10, psi};
    const Vec3d normal = w.pose(j).sample_to_lab.column(2);
    EXPECT_NEAR(kinematics::angle_between_deg(normal, geometry.sample_to_lab(j).column(2)),
                expected, 1e-9)
        << psi;
  }
}

TEST(CameraScene, ZeroOffsetsActAsShiftedJoints) {
  const Ref4Geometry geometry;
  const Joints j{35, -15, 12, 50};
  SceneOptions options;
  options.errors.light_zero_deg = 0.3;
  options.errors.detector_zero_deg = -0.2;
  options.errors.tilt_zero_deg = 0.5;
  options.errors.azimuth_zero_deg = 1.5;
  const CameraScene scene = make_scene(options);
  const PixelSample s = scene.trace(scene.pose(j), {}, 640, 512);
  const auto truth = geometry.forward({35.3, -15.2, 12.5, 51.5});
  const auto nominal = geometry.forward(j);
  expect_near(s.wi, kinematics::to_vector(truth.in), 1e-12, "wi");
  expect_near(s.wo, kinematics::to_vector(truth.out), 1e-12, "wo");
  EXPECT_GT(kinematics::angle_between_deg(s.wi, kinematics::to_vector(nominal.in)), 0.3);
}

TEST(CameraScene, TiltedArmAxisLiftsTheCamera) {
  SceneOptions options;
  const double eps = 0.5;
  options.errors.detector_axis_tilt_x_deg = eps;
  const CameraScene scene = make_scene(options);
  const double alpha = -60;
  const ScenePose pose = scene.pose({10, alpha, 0, 0});
  EXPECT_NEAR(pose.camera.z, 0.45 * std::sin(alpha * kPi / 180) * std::sin(eps * kPi / 180), 1e-15);
  // The axis still meets the origin, so the principal ray still does; ω_o is lifted.
  const PixelSample s = scene.trace(pose, {}, 640, 512);
  expect_near(s.point_sample, {0, 0, 0}, 1e-12, "centre");
  const Vec3d wo_lab = pose.sample_to_lab * s.wo;
  EXPECT_NEAR(wo_lab.z, std::sin(alpha * kPi / 180) * std::sin(eps * kPi / 180), 1e-12);
}

TEST(CameraScene, CameraPanShiftsTheImageByFTimesTanPan) {
  SceneOptions options;
  options.errors.camera_pan_deg = 1.0;
  const CameraScene scene = make_scene(options);
  const ScenePose pose = scene.pose({20, 0, 0, 0});
  double u = 0;
  double v = 0;
  ASSERT_TRUE(scene.project(pose, {0, 0, 0}, u, v));
  EXPECT_NEAR(u, 640 - kPixelsPerTangent * std::tan(kPi / 180), 1e-9);
  EXPECT_NEAR(v, 512, 1e-9);
}

TEST(CameraScene, RadialDistortionRoundTripsThroughProjection) {
  SceneOptions options;
  options.optics.k1 = -0.2;
  options.optics.k2 = 0.05;
  const CameraScene scene = make_scene(options);
  const ScenePose pose = scene.pose({30, -30, 10, 0});
  for (const auto& [u, v] : {std::pair{100.5, 80.5}, {640.5, 900.5}, {1200.5, 1000.5}}) {
    const PixelSample s = scene.trace(pose, {}, u, v);
    ASSERT_NE(s.hit, SurfaceHit::kNothing);
    double pu = 0;
    double pv = 0;
    ASSERT_TRUE(scene.project(pose, s.point_lab, pu, pv));
    EXPECT_NEAR(pu, u, 1e-7);
    EXPECT_NEAR(pv, v, 1e-7);
  }
  // Barrel distortion pulls a corner pixel's ray outwards: it sees farther off-axis.
  const CameraScene ideal = make_scene();
  const double r_d = gonio::norm(scene.trace(pose, {}, 1200.5, 1000.5).point_sample);
  const double r_i = gonio::norm(ideal.trace(pose, {}, 1200.5, 1000.5).point_sample);
  EXPECT_GT(r_d, r_i * 1.001);
}

TEST(CameraScene, BadOptionsAndRoisAreErrorsThatNameTheField) {
  SceneOptions bad;
  bad.optics.f_number = 0;
  auto scene = CameraScene::create(bad, lambert(0.5));
  ASSERT_FALSE(scene);
  EXPECT_NE(scene.error().message.find("optics.f_number = 0"), std::string::npos);
  bad = {};
  bad.errors.sample_height_m = std::nan("");
  scene = CameraScene::create(bad, lambert(0.5));
  ASSERT_FALSE(scene);
  EXPECT_NE(scene.error().message.find("errors.sample_height_m"), std::string::npos);
  bad = {};
  bad.velvet_size_m = 0.01;
  EXPECT_FALSE(CameraScene::create(bad, lambert(0.5)));

  EXPECT_FALSE(Material::lambertian(-0.1));
  EXPECT_FALSE(Material::white_standard(1.5));
  EXPECT_FALSE(Material::tabulated(nullptr, 0));

  const CameraScene good = make_scene();
  auto r = good.render({}, {}, BinnedRoi{1000, 0, 300, 10, 1});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("leaves the 1280 × 1024 sensor"), std::string::npos);
  EXPECT_FALSE(good.render({}, {}, BinnedRoi{0, 0, 10, 10, 3}));
  EXPECT_FALSE(good.render({}, {}, BinnedRoi{0, 0, 10, 10, 1}, 0));
}

// The calibration targets (issue 4).

TEST(CameraScene, ChessboardTargetShadesByPositionAndAveragesEdgePixels) {
  CameraScene scene = make_scene();
  ChessboardTarget t;  // 11 × 8 squares of 4 mm, ρ 0.05 and 0.8
  ASSERT_TRUE(scene.set_target(t));
  ASSERT_NE(scene.target(), nullptr);
  const Joints j{30, 0, 0, 0};
  const ScenePose pose = scene.pose(j);
  const LampState lamp;
  // Square (0, 0), at the (−x, −y) corner, is dark; its neighbours light; the plate's
  // margin beyond the pattern light.
  const double x0 = -0.022 + 0.002, y0 = -0.016 + 0.002;
  const PixelSample dark = scene.shade_point(pose, lamp, {x0, y0, 0});
  const PixelSample light = scene.shade_point(pose, lamp, {x0 + 0.004, y0, 0});
  const PixelSample margin = scene.shade_point(pose, lamp, {0.0235, 0, 0});
  EXPECT_NEAR(dark.brdf, 0.05 / kPi, 1e-12);
  EXPECT_NEAR(light.brdf, 0.8 / kPi, 1e-12);
  EXPECT_NEAR(margin.brdf, 0.8 / kPi, 1e-12);
  EXPECT_NEAR(scene.shade_point(pose, lamp, {x0 + 0.004, y0 + 0.004, 0}).brdf, 0.05 / kPi, 1e-12);
  // Rendered: a pixel inside a square is that square's colour; a pixel on a vertical edge
  // between a dark and a light square is their mix in proportion to its footprint.
  auto image = scene.render(j, lamp, BinnedRoi{}, 2);
  ASSERT_TRUE(image);
  double u = 0, v = 0;
  ASSERT_TRUE(scene.project(pose, pose.sample_origin + pose.sample_to_lab * Vec3d{x0, y0, 0}, u, v));
  const PixelSample inside = scene.trace(pose, lamp, std::floor(u) + 0.5, std::floor(v) + 0.5);
  EXPECT_NEAR(inside.brdf, 0.05 / kPi, 1e-12);
  // The edge x_s = −0.018 (between squares 0 and 1): march along the image row through it.
  double ue = 0, ve = 0;
  ASSERT_TRUE(
      scene.project(pose, pose.sample_origin + pose.sample_to_lab * Vec3d{-0.018, y0, 0}, ue, ve));
  const PixelSample edge = scene.trace(pose, lamp, std::floor(ue) + 0.5, std::floor(ve) + 0.5);
  EXPECT_GT(edge.brdf, 0.05 / kPi + 1e-4);
  EXPECT_LT(edge.brdf, 0.8 / kPi - 1e-4);
  // The footprint's share: the pixel centre's distance to the edge, in pixels, predicts the
  // minority colour's share (the 16 sub-samples resolve it to 1/16).
  const double w = (edge.brdf - 0.8 / kPi) / (0.05 / kPi - 0.8 / kPi);  // dark share
  const double d = std::abs(std::floor(ue) + 0.5 - ue);                 // centre to edge, pixels
  EXPECT_NEAR(std::min(w, 1 - w), 0.5 - d, 1.0 / 16 + 0.02);
  // Mounting a uniform sample removes the target.
  scene.set_sample(lambert(0.3));
  EXPECT_EQ(scene.target(), nullptr);
  EXPECT_NEAR(scene.shade_point(pose, lamp, {x0, y0, 0}).brdf, 0.3 / kPi, 1e-12);
}

TEST(CameraScene, ALargerTargetPlateCoversTheVelvet) {
  CameraScene scene = make_scene();
  ChessboardTarget t;
  t.squares_x = 15;
  t.squares_y = 12;
  t.square_m = 0.005;
  t.plate_m = 0.1;
  ASSERT_TRUE(scene.set_target(t));
  const ScenePose pose = scene.pose({30, 0, 0, 0});
  // (0.035, 0.0) is velvet around a 50 mm sample, and the board's light margin here.
  const PixelSample s = scene.shade_point(pose, {}, {0.0390, 0.0, 0});
  EXPECT_EQ(s.hit, SurfaceHit::kSample);
  EXPECT_NEAR(s.brdf, 0.8 / kPi, 1e-12);
  // Beyond the plate, the velvet again.
  EXPECT_EQ(scene.shade_point(pose, {}, {0.06, 0.0, 0}).hit, SurfaceHit::kVelvet);
}

TEST(CameraScene, TargetValidationNamesTheProblem) {
  CameraScene scene = make_scene();
  ChessboardTarget t;
  t.squares_x = 10;  // 10 + 8 even: symmetric under a half turn
  auto r = scene.set_target(t);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("must be odd"), std::string::npos) << r.error().message;
  t = {};
  t.square_m = 0.005;  // 11 × 5 mm = 55 mm > the 50 mm plate
  r = scene.set_target(t);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("do not fit"), std::string::npos) << r.error().message;
  t = {};
  t.plate_m = 0.2;  // beyond the 150 mm velvet
  EXPECT_FALSE(scene.set_target(t));
  t = {};
  t.dark_reflectance = 1.5;
  r = scene.set_target(t);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("target.dark_reflectance = 1.5"), std::string::npos);
  EXPECT_EQ(scene.target(), nullptr);
  EXPECT_FALSE(Material::mirror(0));
  EXPECT_FALSE(Material::mirror(0.01, 1.5));
}

TEST(CameraScene, MirrorHighlightIsAWellSampledSpotAtTheLampsMirrorImage) {
  auto mirror = Material::mirror();
  ASSERT_TRUE(mirror) << mirror.error().message;
  const CameraScene scene = make_scene({}, *mirror);
  const Joints j{30, -30, 0, 0};  // specular at the sample's centre
  auto image = scene.render(j, {}, BinnedRoi{}, 2);
  ASSERT_TRUE(image);
  double peak = 0;
  int pu = 0, pv = 0;
  for (int y = 0; y < image->roi.height; ++y) {
    for (int x = 0; x < image->roi.width; ++x) {
      if (image->at(x, y) > peak) peak = image->at(x, y), pu = x, pv = y;
    }
  }
  int above_half = 0, above_tenth = 0;
  for (double e : image->electrons_per_s) {
    above_half += e > 0.5 * peak ? 1 : 0;
    above_tenth += e > 0.1 * peak ? 1 : 0;
  }
  std::printf("mirror highlight: peak %.3g e-/s at (%d, %d), %d px above half, %d above a tenth\n",
              peak, pu, pv, above_half, above_tenth);
  // At the image centre (the lamp's mirror image is on the optical axis), and a spot of a
  // few tens of pixels across, not one pixel.
  EXPECT_NEAR(pu, 639.5, 2);
  EXPECT_NEAR(pv, 511.5, 2);
  EXPECT_GT(above_half, 100);
  EXPECT_LT(above_tenth, 40000);
  // Far brighter than a diffuser: a near-mirror at the specular peak.
  EXPECT_GT(peak, 1000 * CameraScene::reference_intensity_w_per_sr());
}

TEST(CameraSimOptions, BuildErrorsTargetMirrorAndLensAreReadByName) {
  auto t = TomlTable::parse_string(R"(
[camera]
k1 = -0.1
k2 = 0.05
principal_x_px = 650.5
[camera.target]
squares_x = 9
squares_y = 6
square_m = 0.005
plate_m = 0.06
[camera.mirror]
alpha = 0.02
[camera.errors]
light_zero_deg = 0.3
tilt_axis_tilt_z_deg = -0.1
tilt_axis_point_z_m = 2e-4
sample_height_m = 0.0002
camera_roll_deg = 0.05
[camera.roi]
width_step = 32
offset_y_step = 8
)",
                                   "inline.toml");
  ASSERT_TRUE(t) << t.error().message;
  auto o = parse_camera_sim(*t, 1);
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_EQ(o->scene.optics.k1, -0.1);
  EXPECT_EQ(o->scene.optics.k2, 0.05);
  EXPECT_EQ(o->scene.optics.cx(), 650.5);
  EXPECT_EQ(o->scene.optics.cy(), 512);
  EXPECT_EQ(o->target.squares_x, 9);
  EXPECT_EQ(o->target.plate_m, 0.06);
  EXPECT_EQ(o->mirror_alpha, 0.02);
  EXPECT_EQ(o->scene.errors.light_zero_deg, 0.3);
  EXPECT_EQ(o->scene.errors.tilt_axis_tilt_z_deg, -0.1);
  EXPECT_EQ(o->scene.errors.tilt_axis_point.z, 2e-4);
  EXPECT_EQ(o->scene.errors.sample_height_m, 2e-4);
  EXPECT_EQ(o->scene.errors.camera_roll_deg, 0.05);
  EXPECT_EQ(o->scene.errors.detector_zero_deg, 0);
  EXPECT_EQ(o->device.roi_steps.width, 32);
  EXPECT_EQ(o->device.roi_steps.height, 2);
  EXPECT_EQ(o->device.roi_steps.offset_x, 16);
  EXPECT_EQ(o->device.roi_steps.offset_y, 8);
}

TEST(CameraSimOptions, BadCalibrationKeysNameTheFileAndLine) {
  const auto error_of = [](const char* text) {
    auto t = TomlTable::parse_string(text, "inline.toml");
    EXPECT_TRUE(t) << t.error().message;
    auto o = parse_camera_sim(*t, 1);
    EXPECT_FALSE(o);
    return o ? std::string() : o.error().message;
  };
  std::string m = error_of("[camera.errors]\nlight_zero_deg = 0.1\ntilt_zero = 0.3\n");
  EXPECT_NE(m.find("inline.toml:3"), std::string::npos) << m;
  EXPECT_NE(m.find("tilt_zero"), std::string::npos) << m;
  m = error_of("[camera.errors]\nsample_height_m = 0.2\n");
  EXPECT_NE(m.find("inline.toml:2"), std::string::npos) << m;
  EXPECT_NE(m.find("sample_height_m"), std::string::npos) << m;
  m = error_of("[camera.target]\nsquares_x = 10\n");
  EXPECT_NE(m.find("must be odd"), std::string::npos) << m;
  EXPECT_NE(m.find("inline.toml"), std::string::npos) << m;
  m = error_of("[camera.mirror]\nroughness = 0.1\n");
  EXPECT_NE(m.find("roughness"), std::string::npos) << m;
  m = error_of("[camera]\nk1 = 3\n");
  EXPECT_NE(m.find("inline.toml:2"), std::string::npos) << m;
  // The region's steps: a size's divides the sensor (1280 × 1024), an offset's fits it.
  m = error_of("[camera.roi]\nheight_step = 2\nwidth_step = 48\n");
  EXPECT_NE(m.find("inline.toml:3"), std::string::npos) << m;
  EXPECT_NE(m.find("48 does not divide the sensor's 1280 pixels"), std::string::npos) << m;
  m = error_of("[camera.roi]\noffset_y_step = 0\n");
  EXPECT_NE(m.find("offset_y_step"), std::string::npos) << m;
  m = error_of("[camera.roi]\nbinning = 2\n");
  EXPECT_NE(m.find("binning"), std::string::npos) << m;
}

}  // namespace
}  // namespace gonio::sim
