// A camera whose region steps are not gonio-sim's defaults: [sim.camera.roi] gives sizes in
// steps of 32 (width) and 4 (height) and offsets in steps of 8 and 4. The engine reads the
// steps from the camera's GenICam nodes; a small grid runs to completion with every frame's
// region on the camera's steps (checked here by arithmetic, not through RoiLimits), holding the
// sample's pixels with the margin around them (from the truth pipeline's mask over the whole
// sensor) and no more than a step beyond, and the Lambertian sample's ρ/π as on the default
// camera.
#include <gtest/gtest.h>

#include <cstdio>

#include "engine_fixture.h"

namespace gonio::engine {
namespace {

using namespace testing;

constexpr int kWidthStep = 32, kHeightStep = 4, kOffsetXStep = 8, kOffsetYStep = 4;

// The pixels the pipeline reads at `joints` on the whole sensor: their bounding box.
Roi mask_box(calibration::Pipeline& pipeline, const kinematics::Joints& joints) {
  const calibration::CameraIntrinsics& c = pipeline.calibration().geometry.intrinsics;
  auto mask = pipeline.sample_mask({0, 0, c.width_px, c.height_px}, joints);
  EXPECT_TRUE(mask) << mask.error().message;
  int u0 = c.width_px, v0 = c.height_px, u1 = -1, v1 = -1;
  if (mask) {
    for (int v = 0; v < c.height_px; ++v)
      for (int u = 0; u < c.width_px; ++u)
        if ((*mask)[std::size_t(v) * std::size_t(c.width_px) + std::size_t(u)] != 0)
          u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
  }
  return {u0, v0, u1 + 1 - u0, v1 + 1 - v0};
}

TEST(EngineRoi, ACameraWithOtherStepsIsReadOnItsOwnSteps) {
  EngineSim rig(
      fmt::format("[sim.camera.roi]\nwidth_step = {}\nheight_step = {}\n"
                  "offset_x_step = {}\noffset_y_step = {}\n",
                  kWidthStep, kHeightStep, kOffsetXStep, kOffsetYStep));
  ASSERT_NO_FATAL_FAILURE(rig.write_truth_calibration());
  EngineOptions options = rig.options();
  const calibration::PipelineOptions pipeline_options = options.pipeline;
  const int margin = options.roi_margin_px;
  auto engine = rig.open(std::move(options));
  ASSERT_NE(engine, nullptr);
  ASSERT_TRUE(EngineSim::wait_idle_homed(*engine));
  auto submitted = engine->submit(request(grid_plan("lambert-roi-steps"), "g.toml"));
  ASSERT_TRUE(submitted) << submitted.error().message;
  ASSERT_TRUE(run_ends_as(*engine, submitted->run));

  auto pipeline =
      calibration::Pipeline::create(truth_calibration().to_pipeline(), pipeline_options);
  ASSERT_TRUE(pipeline) << pipeline.error().message;
  const calibration::CameraIntrinsics& c = pipeline->calibration().geometry.intrinsics;
  store::Store s = open_reader(*engine);
  auto targets = s.targets(submitted->run);
  ASSERT_TRUE(targets);
  ASSERT_EQ(targets->size(), 6u);
  int off_default_steps = 0;
  for (const store::TargetInfo& t : *targets) {
    EXPECT_EQ(t.state, store::TargetState::kDone) << t.index;
    const Roi box = mask_box(*pipeline, t.spec.joints);
    // What the region must hold: the sample's pixels and the margin, within the sensor.
    const int x0 = std::max(0, box.x - margin), y0 = std::max(0, box.y - margin);
    const int x1 = std::min(c.width_px, box.x + box.width + margin);
    const int y1 = std::min(c.height_px, box.y + box.height + margin);
    auto frames = s.frames(submitted->run, t.index);
    ASSERT_TRUE(frames);
    ASSERT_FALSE(frames->empty());
    for (const store::FrameInfo& f : *frames) {
      const Roi& r = f.roi;
      EXPECT_EQ(r.width % kWidthStep, 0) << r.width;
      EXPECT_EQ(r.height % kHeightStep, 0) << r.height;
      EXPECT_EQ(r.x % kOffsetXStep, 0) << r.x;
      EXPECT_EQ(r.y % kOffsetYStep, 0) << r.y;
      EXPECT_LE(r.x, x0);
      EXPECT_LE(r.y, y0);
      EXPECT_GE(r.x + r.width, x1);
      EXPECT_GE(r.y + r.height, y1);
      // No more than a step beyond, each way, of what it must hold.
      EXPECT_GT(r.x, x0 - kOffsetXStep);
      EXPECT_GT(r.y, y0 - kOffsetYStep);
      EXPECT_LT(r.x + r.width, x1 + kWidthStep + kOffsetXStep);
      EXPECT_LT(r.y + r.height, y1 + kHeightStep + kOffsetYStep);
      if (r.x % 16 != 0) ++off_default_steps;
    }
    std::printf("target %d: sample pixels %d×%d at (%d, %d), region %d×%d at (%d, %d)\n", t.index,
                box.width, box.height, box.x, box.y, frames->front().roi.width,
                frames->front().roi.height, frames->front().roi.x, frames->front().roi.y);
    const auto good = good_samples(s, submitted->run, t.index);
    ASSERT_GE(good.size(), 4u) << "target " << t.index;
    double sum = 0;
    for (const brdf::MeasuredSample& m : good)
      sum += m.brdf;
    EXPECT_NEAR(sum / double(good.size()) / kLambertFr, 1, 0.01) << "target " << t.index;
  }
  // The camera's finer offset steps (8) placed regions where 16 could not (this geometry puts
  // the sample's left edge at 543 and 564: offsets 536 and 560).
  std::printf("%d frames at an OffsetX off the default camera's steps of 16\n", off_default_steps);
  EXPECT_GT(off_default_steps, 0);
}

}  // namespace
}  // namespace gonio::engine
