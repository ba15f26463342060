// The simulated instrument for the geometric calibration tests: a CalibrationRig with the
// chessboard target or the mirror mounted, frames rendered in an ROI around what the camera
// is meant to see (for speed), exposures chosen from the scene's expected signal.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>

#include "calibration_rig.h"
#include "chain_truth.h"
#include "gonio/calibration/chessboard.h"
#include "gonio/calibration/gantry_calibration.h"
#include "gonio/calibration/gantry_model.h"
#include "gonio/calibration/mirror_scan.h"

namespace gonio::calibration::testing {

inline ChessboardSpec to_spec(const sim::ChessboardTarget& t) {
  return {t.squares_x, t.squares_y, t.square_m};
}

class GeometricRig {
 public:
  GeometricRig(const sim::SceneOptions& scene, const sim::ChessboardTarget& target)
      : options_(scene), rig_(scene, *sim::Material::lambertian(0.5)), target_(target) {
    auto ok = rig_.scene().set_target(target);
    EXPECT_TRUE(ok) << ok.error().message;
  }

  sim::CameraScene& scene() { return rig_.scene(); }
  const sim::SceneOptions& options() const { return options_; }
  ChessboardSpec spec() const { return to_spec(target_); }

  void mount_target() { EXPECT_TRUE(rig_.scene().set_target(target_)); }
  void mount_mirror() { rig_.scene().set_sample(*sim::Material::mirror()); }

  // The bounding box of the image of the pattern and a border of `border` squares (from the
  // true pose: only the render's extent).
  void plate_box(const Joints& j, double& u0, double& v0, double& u1, double& v1,
                 double border = 1.0) {
    const sim::ScenePose pose = scene().pose(j);
    const double plate = 0.5 * target_.plate_side(options_.sample_size_m);
    const double hx = std::min(plate, (0.5 * target_.squares_x + border) * target_.square_m);
    const double hy = std::min(plate, (0.5 * target_.squares_y + border) * target_.square_m);
    u0 = v0 = 1e9;
    u1 = v1 = -1e9;
    for (double x : {-hx, hx}) {
      for (double y : {-hy, hy}) {
        double u = 0, v = 0;
        scene().project(pose, pose.sample_origin + pose.sample_to_lab * Vec3d{x, y, 0}, u, v);
        u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
      }
    }
  }
  sim::BinnedRoi board_roi(const Joints& j, int margin = 40) {
    double u0, v0, u1, v1;
    plate_box(j, u0, v0, u1, v1);
    return clamp_roi(int(u0) - margin, int(v0) - margin, int(u1) + margin, int(v1) + margin);
  }
  sim::BinnedRoi clamp_roi(int x0, int y0, int x1, int y1) const {
    const int w = options_.optics.width_px, h = options_.optics.height_px;
    x0 = std::clamp(x0, 0, w - 16), y0 = std::clamp(y0, 0, h - 16);
    x1 = std::clamp(x1, x0 + 16, w), y1 = std::clamp(y1, y0 + 16, h);
    return {x0, y0, x1 - x0, y1 - y0, 1};
  }
  // Whether the pattern and half a square of border are on the sensor at j, `margin`
  // pixels inside.
  bool plate_in_frame(const Joints& j, double margin = 4) {
    double u0, v0, u1, v1;
    plate_box(j, u0, v0, u1, v1, 0.5);
    return u0 > margin && v0 > margin && u1 < options_.optics.width_px - margin &&
           v1 < options_.optics.height_px - margin;
  }

  // A noisy frame of the board at j, exposed so that its light squares reach about 60 % of
  // the full well.
  Exposure board_frame(const Joints& j, std::uint64_t frame_number) {
    const sim::ScenePose pose = scene().pose(j);
    sim::PixelSample s = scene().shade_point(pose, {}, {0, 0, 0});
    double rate = s.electrons_per_s;
    if (target_.dark_at(0, 0)) rate *= target_.light_reflectance / target_.dark_reflectance;
    RigShot shot;
    shot.exposure_us = std::clamp(6000.0 / std::max(rate, 1.0) * 1e6, 10.0, 1e7);
    shot.frame_number = frame_number;
    shot.roi = board_roi(j);
    return rig_.expose(j, shot);
  }

  // A noisy frame of the mirror's highlight at j in an ROI around `around` (pixels), the
  // lamp dimmed and the exposure set so that the peak reaches about 60 % of the full well;
  // nullopt when there is no highlight in the ROI.
  std::optional<Exposure> mirror_frame(const Joints& j, double u, double v, int half,
                                       std::uint64_t frame_number) {
    RigShot shot;
    shot.roi = clamp_roi(int(u) - half, int(v) - half, int(u) + half, int(v) + half);
    shot.lamp.relative_output = 0.01;
    shot.frame_number = frame_number;
    const sim::RateImage rates = rig_.rates(j, shot);
    double peak = 0;
    for (double r : rates.electrons_per_s)
      peak = std::max(peak, r);
    if (peak <= 0) return std::nullopt;
    shot.exposure_us = std::clamp(6000.0 / peak * 1e6, 10.0, 1e7);
    if (peak * shot.exposure_us * 1e-6 > 9000) return std::nullopt;  // cannot dim enough
    return rig_.to_exposure(rates, shot);
  }

 private:
  sim::SceneOptions options_;
  CalibrationRig rig_;
  sim::ChessboardTarget target_;
};

// The mirror scan at `poses`: each frame in an ROI around where the nominal model puts the
// highlight, its centroid found; poses whose highlight the model puts off the mirror, or
// whose frame has none, are skipped (as on the instrument).
inline std::vector<MirrorObservation> scan_mirror(GeometricRig& rig,
                                                  const std::vector<Joints>& poses,
                                                  std::uint64_t first_frame = 1000) {
  rig.mount_mirror();
  std::vector<MirrorObservation> out;
  const CameraIntrinsics nominal_camera = CameraIntrinsics::reference();
  std::uint64_t frame = first_frame;
  for (const Joints& j : poses) {
    double u = 0, v = 0;
    if (!predict_highlight(GantryParameters::nominal(), nominal_camera, j, kMirrorScanMaxOffsetM, u,
                           v)) {
      continue;
    }
    auto e = rig.mirror_frame(j, u + 0.5, v + 0.5, 160, ++frame);
    if (!e) continue;
    const std::string label =
        fmt::format("frame {} at α_L = {}°, α_D = {}°", frame, j.light_deg, j.detector_deg);
    auto h = find_highlight(e->frame, label);
    if (!h) continue;
    out.push_back({j, h->u, h->v, label});
  }
  rig.mount_target();
  return out;
}

// The views of the whole geometric calibration of a simulated instrument, as the procedure
// takes them: for the intrinsics, a large board (15 × 12 squares of 5 mm on a 100 mm plate)
// at board_poses(55, 70) turned to eight azimuths; for the gantry, the sample-sized board at
// board_poses(); for the light arm, the mirror scanned at four camera angles. A view whose
// board is not found fails the calling test.
inline GeometricCalibrationInput simulated_calibration_input(const sim::SceneOptions& scene) {
  GeometricCalibrationInput input;
  sim::ChessboardTarget large;
  large.squares_x = 15;
  large.squares_y = 12;
  large.square_m = 0.005;
  large.plate_m = 0.1;
  {
    GeometricRig rig(scene, large);
    const double azimuths[] = {0, 90, 180, 270, 8, 97, 188, 263};
    std::size_t k = 0;
    std::uint64_t frame = 0;
    for (Joints j : board_poses(55, 70)) {
      j.azimuth_deg = azimuths[k++ % std::size(azimuths)];
      if (!rig.plate_in_frame(j)) continue;
      auto v = detect_chessboard(rig.board_frame(j, ++frame).frame, rig.spec(),
                                 fmt::format("intrinsics view {}", frame));
      EXPECT_TRUE(v) << v.error().message;
      if (v) input.intrinsics_views.push_back(std::move(*v));
    }
  }
  GeometricRig rig(scene, sim::ChessboardTarget{});
  std::uint64_t frame = 100;
  for (const Joints& j : board_poses()) {
    auto v = detect_chessboard(rig.board_frame(j, ++frame).frame, rig.spec(),
                               fmt::format("board view {}", frame));
    EXPECT_TRUE(v) << v.error().message;
    if (v) input.board.push_back({j, std::move(*v)});
  }
  input.mirror = scan_mirror(rig, mirror_scan_poses({-12, -25, -40, -55}));
  return input;
}

}  // namespace gonio::calibration::testing
