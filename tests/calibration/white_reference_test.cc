// The instrument constant from the simulated white standard: exact without noise, with the
// certified table in place of R/π, with noise at its standard error, the flat field fitted
// when the data determine it, and the errors that name the frame.
#include "gonio/calibration/white_reference.h"

#include <gtest/gtest.h>

#include "pipeline_fixture.h"
#include "test_env.h"

namespace gonio::calibration {
namespace {

using namespace testing;

struct White {
  GantryParameters truth = random_build_errors(31);
  sim::SceneOptions options = scene_options(truth);
  InstrumentGeometry geometry{to_intrinsics(options.optics), truth};
};

TEST(WhiteReference, RecoversTheInstrumentConstantWithoutNoise) {
  White w;
  CalibrationRig rig(w.options, *sim::Material::white_standard(0.99));
  const WhiteFrame frame{linear_from_rates(rig.rates(kWhitePose, {.roi = kSampleRoi})), kWhitePose};
  WhiteCertificate cert;
  cert.reflectance_factor = 0.99;
  auto ref = measure_white_reference({&frame, 1}, w.geometry, cert);
  ASSERT_TRUE(ref) << ref.error().message;
  const double truth = true_constant(rig.scene());
  std::printf("C = %.9g (truth %.9g, rel %.2g), σ_C/C = %.2g, %zu pixels, flat field: %s\n",
              ref->constant, truth, ref->constant / truth - 1, ref->constant_sigma / ref->constant,
              ref->pixels, ref->report.c_str());
  EXPECT_NEAR(ref->constant / truth, 1.0, 1e-6);
  EXPECT_GT(ref->pixels, 150000u);
  EXPECT_LT(ref->constant_sigma / ref->constant, 1e-4);
  // No vignetting in this instrument: whatever was fitted is ≈ 0.
  EXPECT_NEAR(ref->flat_field.factor(ref->rho_eval * ref->rho_eval), 1.0, 1e-4);

  // A wrong certificate scales C inversely: the reference ratio.
  cert.reflectance_factor = 0.90;
  auto wrong = measure_white_reference({&frame, 1}, w.geometry, cert);
  ASSERT_TRUE(wrong);
  EXPECT_NEAR(wrong->constant / truth, 0.99 / 0.90, 1e-6);
}

brdf::SampleSet lambertian_table(double f_r) {
  brdf::SampleSet set;
  set.origin = "certificate.csv";
  set.has_brdf = true;
  for (double ti : {0.0, 10.0}) {
    for (double to : {30.0, 45.0, 60.0}) {
      for (double dphi : {0.0, 90.0, 180.0}) {
        brdf::Sample s;
        s.theta_i_deg = ti;
        s.theta_o_deg = to;
        s.phi_o_deg = dphi;
        // A slope in θ_o that the trilinear interpolation must follow exactly.
        s.brdf = f_r * (1 + 0.002 * (to - 45));
        set.samples.push_back(s);
      }
    }
  }
  return set;
}

TEST(WhiteReference, UsesTheCertifiedTableWhenGiven) {
  White w;
  // The simulated standard is Lambertian at 0.99; its table says so (slope 0.2 %/° in θ_o
  // around 45°, which the simulated standard does not have: C must move by its mean).
  auto table = CertifiedTable::from_samples(lambertian_table(0.99 / std::numbers::pi));
  ASSERT_TRUE(table) << table.error().message;
  CalibrationRig rig(w.options, *sim::Material::white_standard(0.99));
  const WhiteFrame frame{linear_from_rates(rig.rates(kWhitePose, {.roi = kSampleRoi})), kWhitePose};
  WhiteCertificate cert;
  cert.table = *table;
  cert.table_file = "certificate.csv";
  WhiteReferenceOptions no_ff;
  no_ff.fit_flat_field = false;
  auto ref = measure_white_reference({&frame, 1}, w.geometry, cert, no_ff);
  ASSERT_TRUE(ref) << ref.error().message;
  const double truth = true_constant(rig.scene());
  std::printf("with the table: C/truth = %.6f\n", ref->constant / truth);
  EXPECT_EQ(ref->table_clamped_pixels, 0u);
  // The table is 0.2 %/° off the standard's truth; θ_o spans ±3° about ~45°: C within 1 %.
  EXPECT_NEAR(ref->constant / truth, 1.0, 0.01);
  EXPECT_GT(std::abs(ref->constant / truth - 1), 1e-5);  // the table was used, not R/π
  // Evaluation at a node and between nodes.
  EXPECT_NEAR(table->eval(kinematics::to_vector({0, 0}), kinematics::to_vector({45, 180})),
              0.99 / std::numbers::pi, 1e-15);
  EXPECT_NEAR(table->eval(kinematics::to_vector({5, 0}), kinematics::to_vector({50, 30})),
              0.99 / std::numbers::pi * 1.01, 1e-12);
  bool clamped = false;
  table->eval(kinematics::to_vector({40, 0}), kinematics::to_vector({45, 0}), &clamped);
  EXPECT_TRUE(clamped);
}

TEST(WhiteReference, RefusesAnIncompleteTable) {
  brdf::SampleSet set = lambertian_table(0.3);
  set.samples.erase(set.samples.begin() + 4);
  auto t = CertifiedTable::from_samples(set);
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("certificate.csv"), std::string::npos);
  EXPECT_NE(t.error().message.find("θ_i = 0°, θ_o = 45°, Δφ = 90° is missing"), std::string::npos)
      << t.error().message;
}

TEST(WhiteReference, ReadsTheTableFromASampleFile) {
  gonio::testing::TempDir dir;
  const std::string path = dir.file("white.csv");
  ASSERT_TRUE(brdf::write_sample_file(path, lambertian_table(0.31)));
  auto t = CertifiedTable::read(path);
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->size(), 18u);
  EXPECT_FALSE(CertifiedTable::read(dir.file("absent.csv")));
}

TEST(WhiteReference, NoisyStandardErrorIsHonest) {
  White w;
  CalibrationRig rig(w.options, *sim::Material::white_standard(0.99));
  const double truth = true_constant(rig.scene());
  std::vector<double> c;
  double sigma = 0;
  for (std::uint64_t n = 1; n <= 4; ++n) {
    const WhiteFrame f{linear_from_frame(rig, kWhitePose, kSampleRoi, n), kWhitePose};
    WhiteReferenceOptions o;
    o.fit_flat_field = false;
    auto ref = measure_white_reference({&f, 1}, w.geometry, {}, o);
    ASSERT_TRUE(ref) << ref.error().message;
    c.push_back(ref->constant);
    sigma = ref->constant_sigma;
    std::printf("noisy frame %d: C/truth − 1 = %.2e, σ_C/C = %.2e, χ²/ν = %.3f\n", int(n),
                ref->constant / truth - 1, sigma / ref->constant, ref->reduced_chi2);
    // The sensor's 0.5 % fixed pattern is common to all frames: the error is the pattern's
    // mean over ~2e5 pixels, ≈ 1e-5, plus the shot noise's.
    EXPECT_NEAR(ref->constant / truth, 1.0, 5 * sigma / truth + 3e-5);
  }
}

TEST(WhiteReference, FitsTheFlatFieldWhenTheDataDetermineIt) {
  White w;
  w.options.optics.vignetting_v2 = -0.8;
  w.options.optics.vignetting_v4 = 0;
  // A 100 mm standard seen from three arm positions fills more of the sensor.
  w.options.sample_size_m = 0.10;
  CalibrationRig rig(w.options, *sim::Material::white_standard(0.99));
  const sim::BinnedRoi roi{150, 62, 980, 900, 1};
  std::vector<WhiteFrame> frames;
  for (const Joints& j : {Joints{0, -45, 0, 0}, Joints{0, -30, 0, 0}, Joints{10, -60, 0, 0}})
    frames.push_back({linear_from_rates(rig.rates(j, {.roi = roi}), 0.05), j});
  WhiteReferenceOptions o;
  o.standard_size_m = 0.10;
  auto ref = measure_white_reference(frames, w.geometry, {}, o);
  ASSERT_TRUE(ref) << ref.error().message;
  const double truth = true_constant(rig.scene());
  std::printf("flat field: %s; v2 = %.4f ± %.4f, v4 = %.4f ± %.4f, C/truth − 1 = %.2e\n",
              ref->report.c_str(), ref->flat_field.v2, ref->v2_sigma, ref->flat_field.v4,
              ref->v4_sigma, ref->constant / truth - 1);
  EXPECT_NE(ref->flat_field_model, FlatFieldModel::kCos4);
  EXPECT_NEAR(ref->flat_field.v2, -0.8, 0.02);
  EXPECT_NEAR(ref->constant / truth, 1.0, 1e-4);
  // At the sensor's corner the fitted factor is the true one.
  const double r2 = ref->rho_eval * ref->rho_eval;
  EXPECT_NEAR(ref->flat_field.factor(r2), 1 - 0.8 * r2, 1e-3);

  // One 50 mm frame (ρ ≤ 0.067) of the same instrument, asked for the factor at the corner
  // to 2e-4: not determined, so cos⁴ alone, and it says so.
  White small;
  small.options.optics.vignetting_v2 = -0.8;
  CalibrationRig rig2(small.options, *sim::Material::white_standard(0.99));
  const WhiteFrame one{linear_from_rates(rig2.rates(kWhitePose, {.roi = kSampleRoi})), kWhitePose};
  WhiteReferenceOptions strict;
  strict.flat_field_tolerance = 2e-4;
  auto ref2 = measure_white_reference({&one, 1}, small.geometry, {}, strict);
  ASSERT_TRUE(ref2);
  std::printf("one 50 mm frame: %s\n", ref2->report.c_str());
  EXPECT_EQ(ref2->flat_field_model, FlatFieldModel::kCos4);
  EXPECT_NE(ref2->report.find("do not determine"), std::string::npos);
}

TEST(WhiteReference, ErrorsNameTheFrame) {
  White w;
  CalibrationRig rig(w.options, *sim::Material::white_standard(0.99));
  EXPECT_FALSE(measure_white_reference({}, w.geometry, {}));
  // A ROI in the corner sees only velvet.
  const WhiteFrame corner{linear_from_rates(rig.rates(kWhitePose, {.roi = {0, 0, 64, 64, 1}})),
                          kWhitePose};
  auto r = measure_white_reference({&corner, 1}, w.geometry, {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("frame 0"), std::string::npos) << r.error().message;
  WhiteFrame broken = corner;
  broken.image.variance.pop_back();
  auto b = measure_white_reference({&broken, 1}, w.geometry, {});
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("variance has 4095 elements"), std::string::npos)
      << b.error().message;
  WhiteCertificate bad;
  bad.reflectance_factor = -1;
  auto c = measure_white_reference({&corner, 1}, w.geometry, bad);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("R(0°/45°) = -1"), std::string::npos);
}

TEST(WhiteCertificate, ChecksEachFieldAndStatesItsUncertainty) {
  WhiteCertificate c;
  EXPECT_TRUE(c.validate());
  EXPECT_EQ(c.relative_sigma(), 0);
  EXPECT_EQ(c.describe(),
            "R(0°/45°) = 0.99, uncertainty not stated, serial not stated, certificate date not "
            "stated");
  c.reflectance_factor = 0.952;
  c.reflectance_factor_sigma = 0.0024;
  c.serial = "SRS-95-0417";
  c.certificate_date = "2026-03-01";
  ASSERT_TRUE(c.validate());
  EXPECT_NEAR(c.relative_sigma(), 0.0024 / 0.952, 1e-15);
  EXPECT_EQ(c.describe(),
            "R(0°/45°) = 0.952 ± 0.0024 (k = 1), serial SRS-95-0417, certificate of 2026-03-01");
  EXPECT_TRUE(c.table_name().empty());

  // With a table, its own relative uncertainty; R no longer matters.
  WhiteCertificate t = c;
  t.reflectance_factor_sigma = 0;  // a table replaces R, and its uncertainty R's
  auto table = CertifiedTable::from_samples(lambertian_table(0.95 / std::numbers::pi));
  ASSERT_TRUE(table) << table.error().message;
  t.table = *table;
  t.table_relative_sigma = 0.004;
  ASSERT_TRUE(t.validate());
  EXPECT_EQ(t.relative_sigma(), 0.004);
  EXPECT_EQ(t.table_name(), "certificate.csv");  // its origin, when no file is named
  t.table_file = "/lab/certs/srs95.csv";
  EXPECT_EQ(t.describe(),
            "certified table /lab/certs/srs95.csv (± 0.4 %, k = 1), serial "
            "SRS-95-0417, certificate of 2026-03-01");

  const auto fails = [](WhiteCertificate w, std::string_view text) {
    auto v = w.validate();
    ASSERT_FALSE(v) << text;
    EXPECT_NE(v.error().message.find(text), std::string::npos) << v.error().message;
  };
  WhiteCertificate w = c;
  w.reflectance_factor_sigma = 0.5;
  fails(w, "reflectance_factor_sigma = 0.5: must be in [0, 0.476]");
  w = c;
  w.reflectance_factor_sigma = std::nan("");
  fails(w, "reflectance_factor_sigma = nan");
  w = c;
  w.table_relative_sigma = 0.01;
  fails(w, "table_relative_sigma = 0.01: given without a certified table");
  w = t;
  w.table_relative_sigma = 0.6;
  fails(w, "table_relative_sigma = 0.6: must be in [0, 0.5]");
  w = t;
  w.reflectance_factor_sigma = 0.003;
  fails(w, "reflectance_factor_sigma = 0.003: given with a certified table");
  w = c;
  w.serial = std::string(65, 'x');
  fails(w, "serial");
  w.serial = "SRS\n99";
  fails(w, "must be at most 64 printable characters");
  for (const char* date : {"2026-3-01", "2026-13-01", "2026-02-29", "2026/03/01", "26-03-2026x"}) {
    w = c;
    w.certificate_date = date;
    fails(w, "certificate_date");
  }
  EXPECT_TRUE(check_iso_date("2024-02-29"));  // a leap year
  EXPECT_TRUE(check_iso_date("2000-02-29"));
  EXPECT_FALSE(check_iso_date("1900-02-29"));
  EXPECT_FALSE(check_iso_date("2026-04-31"));
  EXPECT_FALSE(check_iso_date("2026-00-10"));
  EXPECT_FALSE(check_iso_date(""));
}

}  // namespace
}  // namespace gonio::calibration
