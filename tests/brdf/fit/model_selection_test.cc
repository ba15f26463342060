// --model auto on materials whose ground truth is written here, from the papers' formulas in
// angles (tests/brdf/reference_formulas.h: tan θ_h, Snell's law, a complex index), not with
// the library's models: a plastic with Schlick's Fresnel, dielectric Fresnel with grazing
// data, a conductor, rough and near-mirror metals, a sharp Blinn-Phong, data to 89°, 5 %
// gross outliers, brushed (anisotropic) metal, Lambert alone and a clear coat over a rough
// base, each with 2 % multiplicative noise and its σ.
//
// Each must come out as a family that the data support: where the family is decidable
// (Lambert alone stays one parameter, brushed metal is anisotropic, a coat over a base has
// two lobes, a plastic has a Fresnel term), that family; everywhere, a held-out error at
// directions not in the fit, against the noise-free truth, within the noise of what the true
// family reaches on the same data.
#include "gonio/brdf/model_selection.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <functional>
#include <random>
#include <string>
#include <string_view>

#include "gonio/brdf/factory.h"
#include "reference_formulas.h"

namespace gonio::brdf {
namespace {

using testing::Angles;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
constexpr double kEpsilon = 1e-3;  // FitOptions::epsilon

using Truth = std::function<double(const Angles&)>;

// Cook-Torrance with a GGX or Beckmann distribution (Walter et al. 2007, eq. 20, with the
// separable Smith G of eq. 23), in angles, the lobe's axes at phi0.
struct Lobe {
  bool ggx = true;
  double ks = 1, ax = 0.1, ay = 0.1, phi0 = 0;
  std::function<double(double theta_d)> fresnel = [](double) { return 1.0; };

  double operator()(const Angles& a) const {
    const double th = testing::theta_h(a), ph = testing::phi_h(a);
    const double d = ggx ? testing::ref_ggx_d(th, ph, ax, ay, phi0)
                         : testing::ref_beckmann_d(th, ph, ax, ay, phi0);
    auto g1 = [&](double t, double p) {
      return ggx ? testing::ref_ggx_g1(t, p, ax, ay, phi0)
                 : testing::ref_beckmann_g1(t, p, ax, ay, phi0);
    };
    return ks * fresnel(testing::theta_d(a)) * d * g1(a.theta_i, a.phi_i) * g1(a.theta_o, a.phi_o) /
           (4 * std::cos(a.theta_i) * std::cos(a.theta_o));
  }
};

std::function<double(double)> schlick(double f0) {
  return [f0](double t) { return testing::ref_fresnel_schlick(t, f0); };
}
std::function<double(double)> dielectric(double eta) {
  return [eta](double t) { return testing::ref_fresnel_dielectric(t, eta); };
}
std::function<double(double)> conductor(std::complex<double> eta) {
  return [eta](double t) { return testing::ref_fresnel_conductor(t, eta); };
}

Truth plus(double rho, std::vector<Lobe> lobes) {
  return [rho, lobes](const Angles& a) {
    double f = rho / kPi;
    for (const Lobe& l : lobes)
      f += l(a);
    return f;
  };
}

// Blinn's 1977 lobe, normalised as (n + 8)/(8π) cos^n θ_h (Akenine-Möller et al.).
Truth blinn_phong(double rho, double ks, double n) {
  return [=](const Angles& a) {
    return rho / kPi + ks * (n + 8) / (8 * kPi) * std::pow(std::cos(testing::theta_h(a)), n);
  };
}

struct Material {
  std::string name;
  Truth truth;
  std::string true_family;            // the model of the truth's form
  std::vector<std::string> families;  // acceptable choices; empty: any within the noise
  double max_theta_deg = 80;
  double peak = 0.15;  // spread of the samples around the mirror direction, radians
  double outliers = 0;
  std::size_t n = 3000;
};

struct Data {
  FitData fit, test;        // noisy samples to fit; noise-free truth at other directions
  std::vector<bool> gross;  // of fit: the samples made outliers
};

// Half the directions over the hemisphere, half around the mirror direction.
Angles draw(std::mt19937_64& rng, const Material& m) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  const double cmax = std::cos(m.max_theta_deg * kPi / 180);
  while (true) {
    Angles a;
    a.theta_i = std::acos(1 - u(rng) * (1 - cmax));
    a.phi_i = 2 * kPi * u(rng);
    if (u(rng) < 0.5) {
      a.theta_o = std::acos(1 - u(rng) * (1 - cmax));
      a.phi_o = 2 * kPi * u(rng);
      return a;
    }
    const Vec3<double> wi = testing::wi_of(a);
    Vec3<double> v{-wi.x + m.peak * g(rng), -wi.y + m.peak * g(rng), wi.z + m.peak * g(rng)};
    const double len = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
    if (!(v.z / len > cmax)) continue;
    a.theta_o = std::acos(v.z / len);
    a.phi_o = std::atan2(v.y, v.x);
    return a;
  }
}

Data make_data(const Material& m) {
  std::mt19937_64 rng(1234);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  Data d;
  for (std::size_t k = 0; k < m.n + 2000; ++k) {
    const Angles a = draw(rng, m);
    const double f = m.truth(a);
    FitData& out = k < m.n ? d.fit : d.test;
    out.wi.push_back(testing::wi_of(a));
    out.wo.push_back(testing::wo_of(a));
    if (k >= m.n) {
      out.f.push_back(f);
      continue;
    }
    double y = f * (1 + 0.02 * g(rng));
    const bool gross = u(rng) < m.outliers;
    if (gross) y *= 3 + 7 * u(rng);  // 3 to 10 times too high
    d.gross.push_back(gross);
    out.f.push_back(y);
    out.sigma.push_back(0.02 * f + 1e-12);
  }
  return d;
}

// log-RMSE of a fit against the noise-free truth at the test directions.
double heldout_log_rmse(const std::string& model_name, const std::vector<double>& params,
                        const FitData& test) {
  auto model = make_model(model_name);
  EXPECT_TRUE(model) << model.error().message;
  double sum = 0;
  for (std::size_t i = 0; i < test.size(); ++i) {
    const double e = std::log(kEpsilon + model->eval(params.data(), test.wi[i], test.wo[i])) -
                     std::log(kEpsilon + test.f[i]);
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(test.size()));
}

class SelectsTheFamily : public ::testing::TestWithParam<Material> {};

TEST_P(SelectsTheFamily, WithinTheNoiseOfTheTruth) {
  const Material& m = GetParam();
  const Data d = make_data(m);
  auto s = select_model(d.fit, SelectionOptions{});
  ASSERT_TRUE(s) << s.error().message;
  const double chosen = heldout_log_rmse(s->chosen, s->fit.params, d.test);
  // The true family fitted to the same data (robustly where the selection was).
  FitOptions o;
  o.robust = s->outliers.robust ? RobustLoss::kCauchy : RobustLoss::kNone;
  o.robust_scale = s->fit.options.robust_scale;
  auto truth_model = make_model(m.true_family);
  ASSERT_TRUE(truth_model);
  auto t = fit(*truth_model, d.fit, o);
  ASSERT_TRUE(t) << t.error().message;
  const double best = heldout_log_rmse(m.true_family, t->params, d.test);
  RecordProperty("chosen", s->chosen);
  std::printf("%s: chosen %s held-out %.5f, %s %.5f; %d fits, %.2f s\n", m.name.c_str(),
              s->chosen.c_str(), chosen, m.true_family.c_str(), best, s->fits, s->time_s);
  EXPECT_LE(chosen, 1.5 * best + 0.002) << s->reason;
  if (!m.families.empty()) {
    EXPECT_THAT(m.families, ::testing::Contains(s->chosen)) << s->reason;
  }
  EXPECT_FALSE(s->runner_up.empty()) << s->reason;
  ASSERT_NE(s->candidate(s->chosen), nullptr);
  EXPECT_TRUE(s->candidate(s->chosen)->cv.has_value()) << s->reason;
  EXPECT_EQ(s->outliers.detected, m.outliers > 0) << s->reason;
}

const Material kMaterials[] = {
    {"plastic_schlick",
     plus(0.5, {Lobe{true, 1, 0.1, 0.1, 0, schlick(0.04)}}),
     "lambert+ggx_schlick",
     {"lambert+ggx_schlick", "lambert+ggx_dielectric"}},
    {"plastic_dielectric_to_89",
     plus(0.3, {Lobe{true, 1, 0.15, 0.15, 0, dielectric(1.5)}}),
     "lambert+ggx_dielectric",
     {"lambert+ggx_dielectric", "lambert+ggx_schlick"},
     89},
    // Aluminium at 550 nm, n + ik = 0.96 + 6.69i (Rakić 1995), no diffuse term.
    {"conductor_aluminium",
     plus(0, {Lobe{true, 1, 0.2, 0.2, 0, conductor({0.96, 6.69})}}),
     "lambert+ggx_conductor",
     {}},
    // Gold at 650 nm, 0.166 + 3.15i (Johnson and Christy 1972), a rough Beckmann surface.
    {"rough_gold_beckmann",
     plus(0, {Lobe{false, 1, 0.45, 0.45, 0, conductor({0.166, 3.15})}}),
     "lambert+beckmann_conductor",
     {}},
    {"near_mirror_metal",
     plus(0.02, {Lobe{true, 0.9, 0.005, 0.005}}),
     "lambert+ggx",
     {},
     80,
     0.012},
    {"blinn_phong_20000", blinn_phong(0.4, 0.5, 2e4), "lambert+blinn_phong", {}, 80, 0.01},
    {"plastic_5pc_outliers",
     plus(0.5, {Lobe{true, 1, 0.1, 0.1, 0, schlick(0.04)}}),
     "lambert+ggx_schlick",
     {"lambert+ggx_schlick", "lambert+ggx_dielectric"},
     80,
     0.15,
     0.05},
    {"brushed_metal",
     plus(0.02, {Lobe{true, 1, 0.05, 0.3, 0.4, schlick(0.9)}}),
     "lambert+ggx_aniso_schlick",
     {"lambert+ggx_aniso_schlick", "lambert+ggx_aniso", "lambert+ggx_aniso_conductor",
      "lambert+ggx_aniso_dielectric"}},
    {"lambert_only", plus(0.6, {}), "lambert", {"lambert"}},
    {"clear_coat_over_rough_base",
     plus(0.2, {Lobe{true, 1, 0.03, 0.03, 0, schlick(0.04)}, Lobe{true, 0.3, 0.35, 0.35}}),
     "lambert+ggx_schlick+ggx",
     {}},
};

INSTANTIATE_TEST_SUITE_P(Materials, SelectsTheFamily, ::testing::ValuesIn(kMaterials),
                         [](const ::testing::TestParamInfo<Material>& p) { return p.param.name; });

const Material& material(std::string_view name) {
  for (const Material& m : kMaterials)
    if (m.name == name) return m;
  ADD_FAILURE() << "no material " << name;
  return kMaterials[0];
}

// A grown model whose growth does nothing at its optimum (a second lobe of zero scale, an
// anisotropic lobe with equal widths) is never chosen; a finalist of that kind is left out,
// and the reason names it with that degeneracy. On the aluminium material (seen when this
// test was written) two grown models end so, one of them a finalist.
TEST(ModelSelection, IdleGrowthIsLeftOut) {
  const Data d = make_data(material("conductor_aluminium"));
  auto s = select_model(d.fit, SelectionOptions{});
  ASSERT_TRUE(s) << s.error().message;
  int idle = 0, idle_finalists = 0;
  for (const Candidate& c : s->candidates) {
    if (c.level < 2) continue;
    const Degeneracy* at_value = nullptr;
    for (const Degeneracy& g : c.summary.degeneracies)
      if (g.kind == DegeneracyKind::kAtValue && at_value == nullptr) at_value = &g;
    if (at_value == nullptr) continue;
    ++idle;
    EXPECT_NE(c.model, s->chosen) << s->reason;
    if (!c.cv) continue;
    ++idle_finalists;
    EXPECT_THAT(s->reason, HasSubstr(c.model + " is left out: " + at_value->message + "\n"));
  }
  EXPECT_GE(idle, 1) << s->reason;
  EXPECT_GE(idle_finalists, 1) << s->reason;
}

TEST(ModelSelection, RecordsHeldOutAndInSampleErrorsAndTheRunnerUp) {
  const Material& m = material("clear_coat_over_rough_base");
  const Data d = make_data(m);
  auto s = select_model(d.fit, SelectionOptions{});
  ASSERT_TRUE(s) << s.error().message;
  int cross_validated = 0;
  for (const Candidate& c : s->candidates) {
    if (!c.cv) continue;
    ++cross_validated;
    EXPECT_GT(c.cv->heldout, 0);
    EXPECT_GT(c.cv->heldout_se, 0);
    EXPECT_EQ(c.cv->losses.size(), s->cross_validated_on);
  }
  EXPECT_GE(cross_validated, 2);
  const Candidate* runner = s->candidate(s->runner_up);
  ASSERT_NE(runner, nullptr);
  EXPECT_GE(runner->cv->heldout, s->candidate(s->chosen)->cv->heldout);
  EXPECT_THAT(s->reason, HasSubstr("cross-validated"));
  EXPECT_THAT(s->reason, HasSubstr("fits in"));
  EXPECT_GT(s->fits, static_cast<int>(s->candidates.size()));
}

// With outliers, the down-weighted samples are the outliers: the indices flagged are mostly
// those made gross, and most gross ones are flagged. A user can still force a plain fit.
TEST(ModelSelection, SaysWhichSamplesTheRobustFitDownWeighted) {
  const Material& m = material("plastic_5pc_outliers");
  const Data d = make_data(m);
  auto s = select_model(d.fit, SelectionOptions{});
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(s->outliers.robust);
  std::size_t gross = 0, flagged_gross = 0;
  for (bool g : d.gross)
    gross += g ? 1 : 0;
  for (std::size_t i : s->outliers.down_weighted)
    flagged_gross += d.gross[i] ? 1 : 0;
  const std::size_t flagged = s->outliers.down_weighted.size();
  EXPECT_GE(flagged_gross, 0.95 * static_cast<double>(gross)) << flagged << " flagged";
  EXPECT_GE(flagged_gross, 0.9 * static_cast<double>(flagged)) << gross << " gross";
  EXPECT_EQ(s->outliers.weights.size(), flagged);
  SelectionOptions plain;
  plain.detect_outliers = false;
  auto p = select_model(d.fit, plain);
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_FALSE(p->outliers.robust);
  EXPECT_TRUE(p->outliers.down_weighted.empty());
}

TEST(ModelSelection, RefusesBadOptionsByName) {
  SelectionOptions o;
  o.folds = 1;
  auto s = select_model(FitData{}, o);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("folds"));
}

}  // namespace
}  // namespace gonio::brdf
