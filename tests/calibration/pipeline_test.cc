// The pipeline against the simulator's truth: a Lambertian sample to 0.5 % at many poses
// after the white reference, z-scores with noise, a glossy sample against the truth at each
// patch's position (the curvature correction, patch_curvature.h), the flags at grazing, shadowed
// and off-sample poses, and the sample file.
#include "gonio/calibration/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "gonio/brdf/factory.h"
#include "pipeline_fixture.h"

namespace gonio::calibration {
namespace {

using namespace testing;

struct Instrument {
  GantryParameters truth = random_build_errors(77);
  sim::SceneOptions options = scene_options(truth);
  InstrumentGeometry geometry{to_intrinsics(options.optics), truth};

  PipelineCalibration calibrate(bool noise) const {
    CalibrationRig rig(options, *sim::Material::white_standard(0.99));
    const WhiteFrame f{noise ? linear_from_frame(rig, kWhitePose, kSampleRoi, 1000)
                             : linear_from_rates(rig.rates(kWhitePose, {.roi = kSampleRoi})),
                       kWhitePose};
    WhiteReferenceOptions o;
    o.fit_flat_field = false;
    auto ref = measure_white_reference({&f, 1}, geometry, {}, o);
    EXPECT_TRUE(ref) << ref.error().message;
    PipelineCalibration c;
    c.geometry = geometry;
    c.instrument_constant = ref->constant;
    c.instrument_constant_sigma = ref->constant_sigma;
    return c;
  }
};

TEST(Pipeline, LambertianWithinHalfAPercentAtManyPoses) {
  const Instrument inst;
  const PipelineCalibration cal = inst.calibrate(false);
  CalibrationRig rig(inst.options, *sim::Material::lambertian(0.5));
  const double truth = 0.5 / std::numbers::pi;
  auto pipeline = Pipeline::create(cal);
  ASSERT_TRUE(pipeline);
  double worst = 0;
  std::size_t good = 0;
  const auto poses = moderate_poses();
  ASSERT_GE(poses.size(), 6u);
  for (const Joints& j : poses) {
    auto patches = pipeline->process(linear_from_rates(rig.rates(j, {.roi = kSampleRoi})), j);
    ASSERT_TRUE(patches) << patches.error().message;
    std::size_t here = 0;
    for (const PatchSample& p : *patches) {
      if (p.flags != 0) continue;
      ++here;
      worst = std::max(worst, std::abs(p.brdf / truth - 1));
      EXPECT_LE(p.theta_i_deg, 64);
      EXPECT_LE(p.theta_o_deg, 64);
    }
    EXPECT_GT(here, 200u) << "joints " << j.light_deg << ", " << j.detector_deg;
    good += here;
  }
  std::printf(
      "Lambertian ρ = 0.5, %zu poses, %zu unflagged patches: worst |f_r/(ρ/π) − 1| = "
      "%.2e\n",
      poses.size(), good, worst);
  EXPECT_LT(worst, 0.005);
}

TEST(Pipeline, ZScoresWithNoiseHaveUnitSpread) {
  const Instrument inst;
  const PipelineCalibration cal = inst.calibrate(true);
  CalibrationRig rig(inst.options, *sim::Material::lambertian(0.5));
  const double truth = 0.5 / std::numbers::pi;
  double sum = 0, sum2 = 0, rel_sys = 0;
  std::size_t n = 0;
  std::uint64_t frame = 1;
  for (const Joints& j : moderate_poses()) {
    auto patches = process(linear_from_frame(rig, j, kSampleRoi, frame++), j, cal);
    ASSERT_TRUE(patches) << patches.error().message;
    for (const PatchSample& p : *patches) {
      if (p.flags != 0) continue;
      const double z = (p.brdf - truth) / p.sigma;
      sum += z;
      sum2 += z * z;
      rel_sys = p.sigma_sys / p.brdf;
      ++n;
    }
  }
  const double mean = sum / double(n);
  const double spread = std::sqrt(sum2 / double(n) - mean * mean);
  std::printf("noisy: %zu patches, z mean %.3f, spread %.3f; σ_sys/f_r = %.2e\n", n, mean, spread,
              rel_sys);
  EXPECT_GT(n, 1000u);
  EXPECT_GT(spread, 0.8);
  EXPECT_LT(spread, 1.25);
  EXPECT_LT(std::abs(mean), 0.3);
  EXPECT_GT(rel_sys, 0);
}

// The white standard's certified uncertainty is a scale error of every sample: it adds to σ_sys
// in quadrature with σ_C/C and leaves f_r and the statistical σ as they were.
TEST(Pipeline, TheCertificatesUncertaintyEntersTheSystematicSigmaOnly) {
  const Instrument inst;
  PipelineCalibration cal = inst.calibrate(true);
  CalibrationRig rig(inst.options, *sim::Material::lambertian(0.5));
  const Joints j = moderate_poses().front();
  const LinearImage image = linear_from_frame(rig, j, kSampleRoi, 7);
  auto without = process(image, j, cal);
  cal.certificate_relative_sigma = 2.5e-3;
  auto with = process(image, j, cal);
  ASSERT_TRUE(without && with);
  ASSERT_EQ(without->size(), with->size());
  const double rel_c = cal.instrument_constant_sigma / cal.instrument_constant;
  std::size_t n = 0;
  for (std::size_t k = 0; k < with->size(); ++k) {
    const PatchSample &a = (*without)[k], &b = (*with)[k];
    EXPECT_EQ(a.brdf, b.brdf);
    EXPECT_EQ(a.sigma, b.sigma);
    if (a.pixels == 0) continue;
    EXPECT_NEAR(a.sigma_sys / a.brdf, rel_c, 1e-12);
    EXPECT_NEAR(b.sigma_sys / b.brdf, std::hypot(rel_c, 2.5e-3), 1e-12);
    ++n;
  }
  EXPECT_GT(n, 100u);
  cal.certificate_relative_sigma = -1e-3;
  auto refused = Pipeline::create(cal);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("certificate's relative σ -0.001"), std::string::npos)
      << refused.error().message;
}

TEST(Pipeline, GlossyAgainstTheTruthAtEachPatchsPosition) {
  const Instrument inst;
  const PipelineCalibration cal = inst.calibrate(false);
  brdf::Model model = *brdf::make_model("lambert+ggx");
  std::vector<double> params = model.default_parameters();
  params[std::size_t(*model.find_parameter("lambert.rho"))] = 0.3;
  params[std::size_t(*model.find_parameter("ggx.alpha"))] = 0.2;
  auto material = sim::Material::analytic(model, params);
  ASSERT_TRUE(material) << material.error().message;
  CalibrationRig rig(inst.options, *material);
  double worst = 0, worst_mean = 0;
  std::size_t compared = 0;
  for (const Joints& j : {pose_for(30, 0, 30, 180), pose_for(45, 0, 40, 180)}) {
    auto patches = process(linear_from_rates(rig.rates(j, {.roi = kSampleRoi})), j, cal);
    ASSERT_TRUE(patches) << patches.error().message;
    const sim::ScenePose sp = rig.scene().pose(j);
    // The truth: the simulator's f_r at the patch's image position (its pixel centres are at
    // half-integers, the pipeline's at integers). Beside it, the mean of the simulator's f_r
    // over the bin's pixels, which the uncorrected mean would match (complete, unflagged
    // bins only, so every pixel was used).
    struct Compared {
      double measured, at_centre, bin_mean;
    };
    std::vector<Compared> rows;
    double peak = 0;
    for (const PatchSample& p : *patches) {
      if (p.flags != 0 || p.pixels != 256) continue;
      double mean = 0;
      for (int dy = 0; dy < 16; ++dy) {
        for (int dx = 0; dx < 16; ++dx) {
          const double u = kSampleRoi.offset_x + p.bin_col * 16 + dx + 0.5;
          const double v = kSampleRoi.offset_y + p.bin_row * 16 + dy + 0.5;
          mean += rig.scene().trace(sp, {}, u, v).brdf;
        }
      }
      mean /= 256;
      const double centre = rig.scene().trace(sp, {}, p.u_px + 0.5, p.v_px + 0.5).brdf;
      peak = std::max(peak, centre);
      rows.push_back({p.brdf, centre, mean});
    }
    for (const Compared& c : rows) {
      if (c.at_centre < 1e-3 * peak) continue;
      worst = std::max(worst, std::abs(c.measured / c.at_centre - 1));
      worst_mean = std::max(worst_mean, std::abs(c.bin_mean / c.at_centre - 1));
      ++compared;
    }
  }
  std::printf(
      "glossy lambert+ggx (α = 0.2): %zu patches, worst |f_r/truth − 1| = %.2e (the bins' "
      "mean f_r: %.2e)\n",
      compared, worst, worst_mean);
  EXPECT_GT(compared, 500u);
  EXPECT_LT(worst, 2e-5);
  // The curvature correction is what brings the patches to the truth at their position.
  EXPECT_GT(worst_mean, 5 * worst);
}

TEST(Pipeline, FlagsAtGrazingShadowedAndOffSamplePoses) {
  const Instrument inst;
  PipelineCalibration cal = inst.calibrate(false);
  CalibrationRig rig(inst.options, *sim::Material::lambertian(0.5));
  const auto count = [](const std::vector<PatchSample>& v, std::uint16_t flag) {
    return std::count_if(v.begin(), v.end(), [&](const PatchSample& p) { return p.flags & flag; });
  };
  // θ_i ≈ 85° at the centre (less the build errors): part of the sample is beyond 85°.
  // (At grazing incidence θ_i changes little across the sample: ±0.25° here.)
  const Joints grazing{85.1, -30, 0, 0};
  auto g = process(linear_from_rates(rig.rates(grazing, {.roi = kSampleRoi})), grazing, cal);
  ASSERT_TRUE(g);
  double lo = 90, hi = 0;
  for (const PatchSample& p : *g) {
    if (p.pixels == 0) continue;
    lo = std::min(lo, p.theta_i_deg);
    hi = std::max(hi, p.theta_i_deg);
  }
  std::printf("grazing pose: patches' θ_i %.2f … %.2f°, %zu patches\n", lo, hi, g->size());
  EXPECT_GT(count(*g, kPatchGrazing), 50);
  EXPECT_GT(std::count_if(g->begin(), g->end(), [](auto& p) { return p.flags == 0; }), 50);
  // θ_i ≈ 95°: the lamp is behind the sample everywhere.
  const Joints behind{95, -30, 0, 0};
  auto s = process(linear_from_rates(rig.rates(behind, {.roi = kSampleRoi})), behind, cal);
  ASSERT_TRUE(s);
  ASSERT_FALSE(s->empty());
  // Every patch without a usable pixel; all but those wholly in the edge margin shadowed.
  EXPECT_EQ(count(*s, kPatchTooFewPixels), std::ptrdiff_t(s->size()));
  EXPECT_EQ(count(*s, kPatchShadowed | kPatchOffSample), std::ptrdiff_t(s->size()));
  EXPECT_GT(count(*s, kPatchShadowed), std::ptrdiff_t(s->size() * 8 / 10));
  SampleFileLeftOut left;
  const brdf::SampleSet file = to_sample_set(*s, "behind", &left);
  EXPECT_EQ(file.size(), 0u);
  EXPECT_EQ(left.no_pixels, s->size());
  // The sample's edge: patches across it are flagged off-sample and keep the right value.
  const Joints normal = pose_for(20, 0, 30, 180);
  auto e = process(linear_from_rates(rig.rates(normal, {.roi = kSampleRoi})), normal, cal);
  ASSERT_TRUE(e);
  std::size_t edge_ok = 0;
  for (const PatchSample& p : *e) {
    if ((p.flags & kPatchOffSample) && !(p.flags & kPatchTooFewPixels)) {
      EXPECT_NEAR(p.brdf / (0.5 / std::numbers::pi), 1, 0.005);
      ++edge_ok;
    }
  }
  EXPECT_GT(edge_ok, 10u);
  // A ROI that sees only velvet: nothing, unless asked for every bin (all off-sample).
  const sim::BinnedRoi corner{0, 0, 128, 64, 1};
  const LinearImage velvet = linear_from_rates(rig.rates(normal, {.roi = corner}));
  auto none = process(velvet, normal, cal);
  ASSERT_TRUE(none);
  EXPECT_TRUE(none->empty());
  PipelineOptions all;
  all.keep_off_sample_bins = true;
  auto every = process(velvet, normal, cal, all);
  ASSERT_TRUE(every);
  EXPECT_EQ(every->size(), 8u * 4u);
  EXPECT_EQ(count(*every, kPatchOffSample | kPatchTooFewPixels), 32);
  // Saturated pixels flag their patch; an uncalibrated run flags every patch.
  LinearImage sat = linear_from_rates(rig.rates(normal, {.roi = kSampleRoi}));
  sat.flags[sat.index(320, 320)] = kPixelSaturated;
  cal.relative = true;
  auto r = process(sat, normal, cal);
  ASSERT_TRUE(r);
  EXPECT_EQ(count(*r, kPatchSaturated), 1);
  EXPECT_EQ(count(*r, kPatchRelative), std::ptrdiff_t(r->size()));
  EXPECT_EQ(describe_patch_flags(kPatchSaturated | kPatchGrazing), "saturated|grazing");
  EXPECT_EQ(kPatchRejectMask, 411);  // docs/pipeline.md gives the number
}

TEST(Pipeline, SampleFileRowsRoundTrip) {
  const Instrument inst;
  const PipelineCalibration cal = inst.calibrate(false);
  CalibrationRig rig(inst.options, *sim::Material::lambertian(0.5));
  const Joints j = pose_for(30, 0, 45, 180);
  auto patches = process(linear_from_rates(rig.rates(j, {.roi = kSampleRoi})), j, cal);
  ASSERT_TRUE(patches);
  SampleFileLeftOut left;
  const brdf::SampleSet set = to_sample_set(*patches, "run", &left);
  std::erase_if(*patches, [](const PatchSample& p) { return p.pixels == 0; });
  ASSERT_EQ(set.size(), patches->size());
  EXPECT_EQ(left.beyond_horizon, 0u);
  EXPECT_GT(left.no_pixels, 0u);  // bins wholly in the edge margin
  auto back = brdf::parse_samples(brdf::format_samples(set), "run.csv");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), patches->size());
  EXPECT_EQ(back->extra_columns, (std::vector<std::string>{"sigma_sys", "pixels", "flags", "x_mm",
                                                           "y_mm", "u_px", "v_px"}));
  for (std::size_t k = 0; k < patches->size(); ++k) {
    EXPECT_DOUBLE_EQ(back->samples[k].brdf, std::max(0.0, (*patches)[k].brdf));
    EXPECT_DOUBLE_EQ(back->samples[k].theta_o_deg, (*patches)[k].theta_o_deg);
    EXPECT_EQ(back->extra_values[k][2], std::to_string((*patches)[k].flags));
  }
}

TEST(Pipeline, RefusesBadOptionsAndImages) {
  PipelineOptions o;
  o.bin_px = 0;
  EXPECT_NE(o.validate().error().message.find("bin_px = 0"), std::string::npos);
  o = {};
  o.edge_margin_mm = 30;
  EXPECT_NE(o.validate().error().message.find("edge_margin_mm = 30"), std::string::npos);
  o = {};
  o.min_pixels = 1000;
  EXPECT_NE(o.validate().error().message.find("min_pixels = 1000"), std::string::npos);
  PipelineCalibration c;
  c.instrument_constant = 0;
  EXPECT_FALSE(Pipeline::create(c));
  LinearImage img;
  img.roi = {0, 0, 4, 4};
  img.rate.assign(16, 1);
  img.variance.assign(15, 1);
  img.flags.assign(16, 0);
  auto r = process(img, {}, PipelineCalibration{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("variance has 15 elements"), std::string::npos);
  img.variance.assign(16, 1);
  img.roi = {1279, 0, 4, 4};
  auto off = process(img, {}, PipelineCalibration{});
  ASSERT_FALSE(off);
  EXPECT_NE(off.error().message.find("not on the 1280 × 1024 sensor"), std::string::npos);
}

}  // namespace
}  // namespace gonio::calibration
