// The fitter on synthetic data of known truth: noise-free data fitted back to its
// parameters, the hard cases (near-mirror lobes, huge exponents, grazing directions, zero
// specular, outliers, duplicates), uncertainty and its absence, and bad input.
#include "gonio/brdf/fitter.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "gonio/brdf/factory.h"

namespace gonio::brdf {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

Vec3<double> mirror(const Vec3<double>& w) {
  return {-w.x, -w.y, w.z};
}

Vec3<double> normalized(Vec3<double> v) {
  const double n = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  return {v.x / n, v.y / n, v.z / n};
}

// Directions as a sweep would take them: a spread over the hemisphere, and a share
// concentrated around the mirror direction within `peak_width` radians.
FitData synthetic(const Model& model, const std::vector<double>& truth, std::size_t n,
                  double peak_share, double peak_width, double max_theta_deg = 80,
                  std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  FitData d;
  const double tmax = max_theta_deg * kPi / 180;
  while (d.size() < n) {
    const double ti = tmax * std::sqrt(u(rng));
    const Vec3<double> wi = direction_from_angles(ti, 2 * kPi * u(rng));
    Vec3<double> wo;
    if (u(rng) < peak_share) {
      const Vec3<double> m = mirror(wi);
      std::normal_distribution<double> g(0, peak_width);
      wo = normalized({m.x + g(rng), m.y + g(rng), m.z + g(rng)});
    } else {
      wo = direction_from_angles(tmax * std::sqrt(u(rng)), 2 * kPi * u(rng));
    }
    if (wo.z <= std::cos(tmax)) continue;
    d.wi.push_back(wi);
    d.wo.push_back(wo);
    d.f.push_back(model.eval(truth.data(), wi, wo));
  }
  return d;
}

Model model(std::string_view name) {
  auto m = make_model(name);
  EXPECT_TRUE(m) << m.error().message;
  return *m;
}

void expect_params_near(const FitSummary& s, const std::vector<double>& truth, double rel) {
  ASSERT_EQ(s.params.size(), truth.size());
  for (std::size_t j = 0; j < truth.size(); ++j)
    EXPECT_NEAR(s.params[j], truth[j], rel * std::abs(truth[j]) + 1e-12) << s.names[j] << "\n"
                                                                         << s.full_report();
}

TEST(Fitter, LambertIsFittedExactlyWithAStandardError) {
  const Model m = model("lambert");
  const FitData d = synthetic(m, {0.5}, 500, 0, 0);
  auto s = fit(m, d, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  expect_params_near(*s, {0.5}, 1e-9);
  EXPECT_EQ(s->termination, "CONVERGENCE");
  EXPECT_TRUE(s->covariance_ok) << s->covariance_message;
  EXPECT_LT(s->metrics.rmse, 1e-12);
}

// Lambert alone on data far from Lambertian (a glossy lobe, residuals of tens of σ),
// subsampled: a one-parameter problem whose minimum has a closed form. With the log loss and
// σ, r_i = s_i (log(ε + ρ/π) − log(ε + f_i)), s_i = (ε + f_i)/σ_i, so the cost is least at
// log(ε + ρ/π) = Σ s_i² log(ε + f_i) / Σ s_i². The fit must end there, and its identical
// starts must not be reported as disagreeing. "There" is to a thousandth of the standard
// error: the function tolerance stops a cost of 10⁷ within 10⁻⁷ of it, far below the noise.
TEST(Fitter, LambertAloneConvergesToItsClosedFormMinimum) {
  const Model glossy = model("lambert+ggx");
  FitData d = synthetic(glossy, {0.5, 0.6, 0.1}, 20000, 0.5, 0.15);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 0.02);
  for (double& f : d.f) {
    d.sigma.push_back(0.02 * f);
    f *= 1 + g(rng);
  }
  const FitOptions o;
  double num = 0, den = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double s = (o.epsilon + d.f[i]) / d.sigma[i];
    num += s * s * std::log(o.epsilon + d.f[i]);
    den += s * s;
  }
  const double rho = kPi * (std::exp(num / den) - o.epsilon);
  auto s = fit(model("lambert"), d, o);
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(s->subsampled);
  ASSERT_TRUE(s->covariance_ok);
  EXPECT_NEAR(s->params[0], rho, 1e-3 * s->stderrs[0]) << s->full_report();
  EXPECT_FALSE(s->multimodal) << s->multimodality;
  EXPECT_EQ(s->termination, "CONVERGENCE");
}

TEST(Fitter, NoiseFreeLambertPlusGgxComesBackToItsParameters) {
  const Model m = model("lambert+ggx");
  const std::vector<double> truth = {0.3, 0.6, 0.2};  // rho, ks, alpha
  const FitData d = synthetic(m, truth, 4000, 0.4, 0.2);
  for (FitLoss loss : {FitLoss::kLog, FitLoss::kRelative, FitLoss::kCosineL2}) {
    FitOptions o;
    o.loss = loss;
    auto s = fit(m, d, o);
    ASSERT_TRUE(s) << s.error().message;
    SCOPED_TRACE(std::string(to_string(loss)));
    expect_params_near(*s, truth, 1e-6);
    EXPECT_FALSE(s->multimodal) << s->multimodality;
  }
}

// Noise-free data of the hard cases fitted back to its parameters, to 10⁻⁶, with the
// default options.
struct RoundTrip {
  std::string name;
  std::string model;
  std::vector<double> truth;
  std::size_t n;                  // samples
  double peak_share, peak_width;  // of synthetic()
  double max_theta_deg = 80;
};

void PrintTo(const RoundTrip& c, std::ostream* os) {
  *os << c.name;
}

class FitterRoundTrip : public ::testing::TestWithParam<RoundTrip> {};

TEST_P(FitterRoundTrip, ComesBackToItsParameters) {
  const RoundTrip& c = GetParam();
  const Model m = model(c.model);
  const FitData d = synthetic(m, c.truth, c.n, c.peak_share, c.peak_width, c.max_theta_deg);
  auto s = fit(m, d, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  expect_params_near(*s, c.truth, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(
    Fitter, FitterRoundTrip,
    ::testing::Values(
        RoundTrip{"NearMirrorGgxWithSamplesAtThePeak",
                  "lambert+ggx",
                  {0.05, 0.9, 0.005},
                  6000,
                  0.7,
                  0.01},
        RoundTrip{"PhongExponentOfTenThousand", "lambert+phong", {0.2, 0.7, 1e4}, 6000, 0.7, 0.01},
        RoundTrip{"GrazingDirectionsUpTo89Point5Degrees",
                  "lambert+ggx",
                  {0.4, 0.5, 0.3},
                  3000,
                  0.3,
                  0.2,
                  89.5},
        RoundTrip{"SpecularOnly", "ggx", {0.8, 0.1}, 2000, 0.5, 0.1}),
    [](const ::testing::TestParamInfo<RoundTrip>& c) { return c.param.name; });

// Above start_subsample samples the starts run on a subset and only the winner on all the
// data: the answer must still be the full data's, to the same 1e-6, and the summary must
// say that the subset was used; the same fit without the subset agrees with it.
TEST(Fitter, LargeDataTakesTheSubsetPathToTheSameAnswer) {
  const Model m = model("lambert+ggx");
  const std::vector<double> truth = {0.2, 0.7, 0.08};
  const FitData d = synthetic(m, truth, 50000, 0.5, 0.1, 85, 11);
  auto s = fit(m, d, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_TRUE(s->subsampled);
  expect_params_near(*s, truth, 1e-6);
  EXPECT_TRUE(s->covariance_ok) << s->covariance_message;
  FitOptions whole;
  whole.start_subsample = 0;
  auto w = fit(m, d, whole);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_FALSE(w->subsampled);
  for (std::size_t j = 0; j < truth.size(); ++j)
    EXPECT_NEAR(s->params[j], w->params[j], 1e-7 * std::abs(truth[j])) << s->names[j];
  FitOptions bad;
  bad.start_subsample = -1;
  auto b = fit(m, d, bad);
  ASSERT_FALSE(b);
  EXPECT_THAT(b.error().message, HasSubstr("start_subsample"));
}

TEST(Fitter, ZeroSpecularIsFoundAndSaidToBeUnidentifiable) {
  const Model m = model("lambert+ggx");
  const Model lambert = model("lambert");
  const FitData d = synthetic(lambert, {0.5}, 1000, 0.3, 0.1);
  auto s = fit(m, d, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_NEAR(s->params[0], 0.5, 1e-6);
  EXPECT_LT(s->params[1], 1e-6);  // no specular
  // With ks = 0 the roughness has no effect: no standard errors, and the reason.
  EXPECT_FALSE(s->covariance_ok);
  EXPECT_THAT(s->covariance_message, HasSubstr("rank-deficient"));
  // The BRDF itself is right everywhere.
  EXPECT_LT(s->metrics.max_rel_err, 1e-5);
}

TEST(Fitter, ARobustLossKeepsTheFitThroughGrossOutliers) {
  const Model m = model("lambert+ggx");
  const std::vector<double> truth = {0.3, 0.6, 0.2};
  FitData d = synthetic(m, truth, 4000, 0.4, 0.2);
  std::mt19937_64 rng(3);
  for (std::size_t i = 0; i < d.size(); i += 20)
    d.f[i] *= (rng() % 2 ? 10.0 : 0.05);  // 5 %
  FitOptions plain;
  auto bad = fit(m, d, plain);
  ASSERT_TRUE(bad) << bad.error().message;
  FitOptions robust;
  robust.robust = RobustLoss::kCauchy;
  robust.robust_scale = 0.05;
  auto good = fit(m, d, robust);
  ASSERT_TRUE(good) << good.error().message;
  // Without it, the outliers pull the fit away; with it, it stays close to the truth.
  double worst_plain = 0, worst_robust = 0;
  for (std::size_t j = 0; j < truth.size(); ++j) {
    worst_plain = std::max(worst_plain, std::abs(bad->params[j] - truth[j]) / truth[j]);
    worst_robust = std::max(worst_robust, std::abs(good->params[j] - truth[j]) / truth[j]);
  }
  std::printf("outliers: worst relative parameter error %.2e plain, %.2e robust\n", worst_plain,
              worst_robust);
  EXPECT_LT(worst_robust, 2e-3);
  EXPECT_LT(worst_robust, worst_plain / 5);
}

TEST(Fitter, DuplicatedSamplesChangeNothing) {
  const Model m = model("lambert+ggx");
  const std::vector<double> truth = {0.3, 0.6, 0.2};
  FitData d = synthetic(m, truth, 1500, 0.4, 0.2);
  FitData twice = d;
  twice.wi.insert(twice.wi.end(), d.wi.begin(), d.wi.end());
  twice.wo.insert(twice.wo.end(), d.wo.begin(), d.wo.end());
  twice.f.insert(twice.f.end(), d.f.begin(), d.f.end());
  auto s = fit(m, twice, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  expect_params_near(*s, truth, 1e-6);
}

TEST(Fitter, SigmaGivesChiSquareStandardErrors) {
  const Model m = model("lambert+ggx");
  const std::vector<double> truth = {0.3, 0.6, 0.2};
  FitData d = synthetic(m, truth, 3000, 0.4, 0.2);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double sigma = 0.01 * d.f[i];
    d.sigma.push_back(sigma);
    d.f[i] = std::max(0.0, d.f[i] + sigma * g(rng));
  }
  auto s = fit(m, d, FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(s->covariance_ok) << s->covariance_message;
  // The truth within four standard errors of every estimate, and the errors small.
  for (std::size_t j = 0; j < truth.size(); ++j) {
    EXPECT_LT(std::abs(s->params[j] - truth[j]), 4 * s->stderrs[j]) << s->names[j];
    EXPECT_LT(s->stderrs[j], 0.01 * truth[j]) << s->names[j];
  }
  // χ²/dof near 1.
  const double dof = static_cast<double>(d.size() - 3);
  EXPECT_NEAR(2 * s->final_cost / dof, 1.0, 0.1);
}

// The systematic standard error is what one standard deviation of the data's common scale
// error does to the fit: compared with the shift of a second fit of the same data scaled by
// 1 + u (σ with it), started from the first fit's solution, for losses, a robust loss, a
// Fresnel model, a model on the Jets, σ not used and per-sample weights. Without sigma_sys
// there is none.
TEST(Fitter, TheSystematicStandardErrorIsTheShiftOfARefitUnderTheCommonScale) {
  struct Case {
    const char* model;
    std::vector<double> truth;
    FitLoss loss;
    RobustLoss robust;
    bool use_sigma = true;
    bool weights = false;
  };
  const Case cases[] = {
      {"lambert+ggx", {0.3, 0.6, 0.2}, FitLoss::kLog, RobustLoss::kNone},
      {"lambert+ggx", {0.3, 0.6, 0.2}, FitLoss::kRelative, RobustLoss::kNone},
      {"lambert+ggx", {0.3, 0.6, 0.2}, FitLoss::kLog, RobustLoss::kHuber},
      {"lambert+ggx_schlick", {0.2, 0.8, 0.15, 0.04}, FitLoss::kLog, RobustLoss::kNone},
      {"lambert+ashikhmin_shirley_lobe", {0.2, 0.5, 60}, FitLoss::kCosineL2, RobustLoss::kNone},
      {"lambert+ggx", {0.3, 0.6, 0.2}, FitLoss::kLog, RobustLoss::kNone, false},
      {"lambert+ggx", {0.3, 0.6, 0.2}, FitLoss::kRelative, RobustLoss::kNone, true, true},
  };
  constexpr double u = 2e-3;  // the scale's relative σ
  for (const Case& c : cases) {
    SCOPED_TRACE(::testing::Message()
                 << c.model << ", loss " << to_string(c.loss) << ", robust " << to_string(c.robust)
                 << ", σ used " << c.use_sigma << ", weights " << c.weights);
    const Model m = model(c.model);
    ASSERT_EQ(m.num_parameters(), int(c.truth.size()));
    FitData d = synthetic(m, c.truth, 3000, 0.4, 0.2);
    std::mt19937_64 rng(21);
    std::normal_distribution<double> g(0, 1);
    for (std::size_t i = 0; i < d.size(); ++i) {
      const double sigma = 0.01 * d.f[i] + 1e-4;
      d.sigma.push_back(sigma);
      d.f[i] = std::max(0.0, d.f[i] + sigma * g(rng));
      d.sigma_sys.push_back(u * d.f[i]);
      if (c.weights) d.weight.push_back(0.5 + 1.5 * std::uniform_real_distribution<>()(rng));
    }
    FitOptions o;
    o.loss = c.loss;
    o.robust = c.robust;
    o.use_sigma = c.use_sigma;
    auto s = fit(m, d, o);
    ASSERT_TRUE(s) << s.error().message;
    ASSERT_TRUE(s->covariance_ok) << s->covariance_message;
    ASSERT_EQ(s->stderrs_systematic.size(), c.truth.size());
    EXPECT_NEAR(s->scale_sigma_rel, u, 1e-12);
    FitData scaled = d;
    for (std::size_t i = 0; i < d.size(); ++i) {
      scaled.f[i] *= 1 + u;
      scaled.sigma[i] *= 1 + u;
    }
    FitOptions again = o;
    again.initial = s->params;
    auto moved = fit(m, scaled, again);
    ASSERT_TRUE(moved) << moved.error().message;
    for (std::size_t j = 0; j < c.truth.size(); ++j) {
      const double shift = std::abs(moved->params[j] - s->params[j]);
      EXPECT_NEAR(s->stderrs_systematic[j], shift, 0.02 * shift + 0.01 * s->stderrs[j])
          << s->names[j] << ": stat " << s->stderrs[j];
      EXPECT_DOUBLE_EQ(s->stderrs_total[j], std::hypot(s->stderrs[j], s->stderrs_systematic[j]));
    }
    EXPECT_THAT(s->brief_report(), HasSubstr("systematic"));
  }
  const Model m = model("lambert+ggx");
  auto plain = fit(m, synthetic(m, {0.3, 0.6, 0.2}, 800, 0.4, 0.2), FitOptions{});
  ASSERT_TRUE(plain) << plain.error().message;
  EXPECT_TRUE(plain->stderrs_systematic.empty());
  EXPECT_TRUE(plain->stderrs_total.empty());
}

TEST(Fitter, RefusesTooFewSamplesAndBadValuesByRow) {
  const Model m = model("lambert+ggx");
  FitData d = synthetic(m, {0.3, 0.6, 0.2}, 3, 0, 0);
  auto s = fit(m, d, FitOptions{});
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("3 samples for a model with 3 parameters"));
  d = synthetic(m, {0.3, 0.6, 0.2}, 50, 0, 0);
  d.f[7] = std::nan("");
  d.f[9] = -1;
  d.wi[12] = {0, 0, -1};
  s = fit(m, d, FitOptions{});
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("3 samples"));
  EXPECT_THAT(s.error().message, HasSubstr("rows 7, 9, 12"));
  FitOptions o;
  o.refine = 50;
  s = fit(m, synthetic(m, {0.3, 0.6, 0.2}, 50, 0, 0), o);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("fit option refine = 50: must be in [1, starts]"));
}

TEST(Fitter, ReportsSayWhatHappened) {
  const Model m = model("lambert+ggx");
  auto s = fit(m, synthetic(m, {0.3, 0.6, 0.2}, 800, 0.4, 0.2), FitOptions{});
  ASSERT_TRUE(s) << s.error().message;
  const std::string brief = s->brief_report();
  EXPECT_THAT(brief, HasSubstr("lambert+ggx: CONVERGENCE"));
  EXPECT_THAT(brief, HasSubstr("±"));
  EXPECT_THAT(brief, HasSubstr("bic="));
  const std::string full = s->full_report();
  EXPECT_THAT(full, HasSubstr("loss log"));
  EXPECT_THAT(full, HasSubstr("refined to"));
  // Lambert + GGX has a hand-written Jacobian (brdf/src/fitter_analytic.h), with Ceres on
  // these 800 samples (no refinement on a larger set).
  EXPECT_EQ(s->solver, "Ceres DENSE_QR, hand-written Jacobian");
  EXPECT_THAT(full, HasSubstr("solver: Ceres DENSE_QR, hand-written Jacobian"));
}

}  // namespace
}  // namespace gonio::brdf
