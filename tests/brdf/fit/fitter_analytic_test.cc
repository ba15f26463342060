// The fitter's hand-written Jacobian for Lambert + Blinn-Phong and for Lambert + the
// microfacet lobes, GGX and Beckmann, isotropic and anisotropic, with each Fresnel term, and
// Ward's (brdf/fit/src/fitter_analytic.h, fitter_microfacet.h, fitter_microfacet_aniso.h,
// fitter_ward.h), and its own normal-equations Levenberg-Marquardt
// (brdf/fit/src/fitter_normal_lm.h): ceres::GradientChecker on hard parameter points
// (n = 10⁴, α from 0.0005 to 1, Fresnel parameters over their ranges, grazing directions,
// every loss, with and without σ and weights, robust losses), the Jets of the model's
// template as the reference (values bit-identical for Blinn-Phong, within 10⁻¹³ for the
// microfacet lobes, derivatives to rounding), the LM against Ceres on the same problem, and
// whole fits on either path to the same answer.
#include "fitter_analytic.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "fitter_normal_lm.h"
#include "fitter_residual.h"
#include "gonio/brdf/factory.h"
#include "gonio/brdf/fitter.h"
#include "gonio/brdf/half_difference.h"
#include "gonio/brdf/parameter.h"

namespace gonio::brdf {
namespace {

using internal::AnalyticModel;
using internal::AnalyticResiduals;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;

Model model(std::string_view name) {
  auto m = make_model(name);
  EXPECT_TRUE(m) << m.error().message;
  return *m;
}

std::vector<double> to_u(const Model& m, const std::vector<double>& p) {
  std::vector<double> u(p.size());
  for (std::size_t j = 0; j < p.size(); ++j)
    u[j] = to_unconstrained(m.parameters()[j], p[j]);
  return u;
}

// Uniform draws from [0, 1), seeded.
class Draws {
 public:
  explicit Draws(std::uint64_t seed) : rng_(seed) {}
  double operator()() { return u_(rng_); }

 private:
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> u_{0, 1};
};

// For each t, four pairs of directions at the half angle theta_h(t), of difference angles from
// 5° to theta_d_max, around φ_d = 90° (which keeps both directions above the horizon); those
// with a direction below it are left out.
void add_half_angle_pairs(FitData& d, const std::vector<double>& ts,
                          const std::function<double(double)>& theta_h, double theta_d_max_deg,
                          Draws& u) {
  for (double t : ts) {
    for (int k = 0; k < 4; ++k) {
      HalfDifference hd;
      hd.theta_h = theta_h(t);
      hd.phi_h = 2 * kPi * u();
      hd.theta_d = (5.0 + (theta_d_max_deg - 5.0) * (k / 3.0)) * kPi / 180;
      hd.phi_d = kPi / 2 + 0.3 * (u() - 0.5);
      const auto [wi, wo] = from_half_difference(hd);
      if (!(wi.z > 0 && wo.z > 0)) continue;
      d.wi.push_back(wi);
      d.wo.push_back(wo);
    }
  }
}

// The measurements at d's directions: m at p off by 2 % to 6 % either way, so that no
// residual is near 0 (nor, with the robust scales below, near the robust losses' kink); with
// `sigma` a standard deviation of 1 % + 10⁻⁴, with `weight` weights from 0.5 to 2.
void add_measurements(FitData& d, const Model& m, const std::vector<double>& p, bool sigma,
                      bool weight, Draws& u) {
  for (std::size_t i = 0; i < d.wi.size(); ++i) {
    const double off = (u() < 0.5 ? -1 : 1) * (0.02 + 0.04 * u());
    const double f = m.eval(p.data(), d.wi[i], d.wo[i]) * (1 + off);
    d.f.push_back(f);
    if (sigma) d.sigma.push_back(0.01 * f + 1e-4);
    if (weight) d.weight.push_back(0.5 + 1.5 * u());
  }
}

// Directions where the lobe of exponent n matters: half vectors at n sin²θ_h / 2 from 0 (the
// peak) to 6 (e^−6 of it), difference angles from 5° to theta_d_max (89.4°: both directions
// grazing), and with `broad` a few pairs far from the peak; measurements off the model by a
// few per cent.
FitData lobe_data(const Model& m, const std::vector<double>& p, double theta_d_max_deg, bool sigma,
                  bool weight, bool broad = true, std::uint64_t seed = 3) {
  Draws u(seed);
  FitData d;
  const double n = p[2];
  add_half_angle_pairs(
      d, {0.0, 0.05, 0.3, 1.0, 2.5, 6.0},
      [n](double t) { return std::asin(std::min(1.0, std::sqrt(2 * t / std::max(n, 1.0)))); },
      theta_d_max_deg, u);
  for (int k = 0; k < 6 && broad; ++k) {  // where only the diffuse term is seen for large n
    d.wi.push_back(direction_from_angles_deg(10 + 12 * k, 30 * k));
    d.wo.push_back(direction_from_angles_deg(70 - 10 * k, 200 + 25 * k));
  }
  add_measurements(d, m, p, sigma, weight, u);
  return d;
}

struct Point {
  std::string name;
  std::vector<double> params;  // ρ, k_s, n
  double theta_d_max_deg;
};

const std::vector<Point>& points() {
  static const std::vector<Point> p = {
      {"plastic n=200", {0.25, 0.4, 200}, 60},       {"mirror-like n=1e4", {0.02, 0.8, 1e4}, 60},
      {"n=1e4 to 89.4 deg", {0.05, 0.6, 1e4}, 89.4}, {"broad n=2, grazing", {0.5, 0.05, 2}, 89.4},
      {"dark diffuse n=5e5", {1e-3, 1.0, 5e5}, 80},
  };
  return p;
}

struct LossCase {
  FitLoss loss;
  RobustLoss robust;
  bool sigma, weight;
};

std::string describe(const LossCase& c) {
  return std::string(to_string(c.loss)) + ", robust " + std::string(to_string(c.robust)) +
         (c.sigma ? ", sigma" : "") + (c.weight ? ", weights" : "");
}

std::vector<LossCase> loss_cases() {
  std::vector<LossCase> out;
  for (FitLoss loss : {FitLoss::kLog, FitLoss::kRelative, FitLoss::kCosineL2})
    for (bool sigma : {false, true})
      for (bool weight : {false, true})
        out.push_back({loss, RobustLoss::kNone, sigma, weight});
  out.push_back({FitLoss::kLog, RobustLoss::kHuber, false, false});
  out.push_back({FitLoss::kLog, RobustLoss::kCauchy, true, false});
  out.push_back({FitLoss::kRelative, RobustLoss::kHuber, false, true});
  return out;
}

// Ridders' differences from a first step of 10⁻⁵ of the parameter instead of Ceres's 10⁻²:
// the robust losses are C¹ but not C² where |r| = δ, and with σ the residuals are a hundred δ,
// where the Cauchy residual turns within 10⁻⁴ of log n; a first step across either spoils
// the extrapolation (2.31 for 2.42 at a Huber residual of 1.009 δ; 2.9 for 24.0 with
// Cauchy). Plain central differences of 10⁻⁶ and 10⁻⁸ agree with the hand-written values.
ceres::NumericDiffOptions numeric_options() {
  ceres::NumericDiffOptions o;
  o.ridders_relative_initial_step_size = 1e-5;
  return o;
}

// The fit options of a loss case; the robust losses' scale a quarter of the smallest residual
// (with σ, where the residuals are a hundred times larger, likewise), so that the residuals
// are on their outer branches.
FitOptions loss_options(const LossCase& lc) {
  FitOptions o;
  o.loss = lc.loss;
  o.robust = lc.robust;
  o.robust_scale = lc.sigma ? 0.5 : 0.005;
  return o;
}

// Two samples on the horizon, measured 0.1 (σ 0.01 and weight 1 where the case has them):
// ω_o with z = 0, and ω_i with z = 0.
void add_horizon_pairs(FitData& d, const LossCase& lc) {
  d.wi.push_back(direction_from_angles_deg(30, 0));
  d.wo.push_back({-1, 0, 0});
  d.wi.push_back({0, 1, 0});
  d.wo.push_back(direction_from_angles_deg(40, 90));
  for (int k = 0; k < 2; ++k) {
    d.f.push_back(0.1);
    if (lc.sigma) d.sigma.push_back(0.01);
    if (lc.weight) d.weight.push_back(1.0);
  }
}

// The hand-written residuals of m on d under `options`, with the options and per-sample terms
// they refer to (so not copyable).
struct Residuals {
  Residuals(const Model& m, const AnalyticModel& analytic, const FitData& d, FitOptions options,
            int threads = 1)
      : o(std::move(options)),
        terms(internal::sample_terms(d, o, threads)),
        res(m, analytic, d, terms, o, threads) {}
  Residuals(const Residuals&) = delete;
  Residuals& operator=(const Residuals&) = delete;

  const FitOptions o;
  const internal::SampleTermsVector terms;
  const AnalyticResiduals res;
};

// A GradientChecker probe at `params` (m's parameters), to 10⁻⁶ relative; a failure says
// `what` was probed.
//
// With column_floor > 0, an entry that the checker finds off passes when it is within 10⁻⁶ of
// column_floor times the largest entry of its column: for the angle of an anisotropic lobe,
// whose derivative is 10⁻⁸ of its column's largest where the half vector is at the normal,
// and where Ridders' differences in degrees are 10⁻¹⁰ off, below what they resolve there; and
// for Ward, whose ∂r/∂ρ under the Cauchy loss at 89.5° is 2·10⁻⁴ of its column and 1.006·10⁻⁶
// off.
void expect_probe_passes(const ceres::GradientChecker& checker, const Model& m,
                         const std::vector<double>& params, const std::string& what,
                         double column_floor = 0) {
  const std::vector<double> u = to_u(m, params);
  const double* blocks[] = {u.data()};
  ceres::GradientChecker::ProbeResults results;
  if (checker.Probe(blocks, 1e-6, &results)) return;
  const auto& a = results.jacobians[0];
  const auto& b = results.numeric_jacobians[0];
  double worst = 0;  // in units of 10⁻⁶ of the entry or of the column's floor
  for (Eigen::Index col = 0; col < b.cols(); ++col) {
    const double floor = column_floor * b.col(col).cwiseAbs().maxCoeff();
    for (Eigen::Index row = 0; row < b.rows(); ++row)
      worst = std::max(worst, std::abs(a(row, col) - b(row, col)) /
                                  (1e-6 * std::max(std::abs(b(row, col)), floor) + 1e-300));
  }
  EXPECT_LE(worst, 1.0) << what << ": worst relative " << results.maximum_relative_error << "\n"
                        << results.error_log;
}

// ceres::GradientChecker over m's hand-written Jacobian on d (loss case lc) at pt and off it:
// the lobe's width (n or α) scaled by e^shift and k_s by 1 + 0.2 shift, for shifts 0, 0.3 and
// −0.5, the robust losses at the truth only, where the residuals are known to be clear of their
// kink. With `lobe_only` the model is the lobe alone (ρ dropped from the parameters). Returns
// the number of probes.
int probe_around(const Model& m, const AnalyticModel& analytic, const FitData& d, const Point& pt,
                 const LossCase& lc, bool lobe_only = false, double column_floor = 0) {
  const Residuals r(m, analytic, d, loss_options(lc));
  const auto cost = internal::make_analytic_block_cost(r.res, 0, d.size());
  const std::vector<const ceres::Manifold*>* manifolds = nullptr;
  const ceres::GradientChecker checker(cost.get(), manifolds, numeric_options());
  int probes = 0;
  for (double shift : {0.0, 0.3, -0.5}) {
    if (lc.robust != RobustLoss::kNone && shift != 0.0) continue;
    std::vector<double> p = pt.params;
    p[2] *= std::exp(shift);
    p[1] *= 1 + 0.2 * shift;
    if (lobe_only) p.erase(p.begin());
    expect_probe_passes(
        checker, m, p,
        (::testing::Message() << pt.name << ", " << describe(lc) << ", shift " << shift)
            .GetString(),
        column_floor);
    ++probes;
  }
  return probes;
}

// The hand-written residuals with the derivative in u[column] (by default the lobe's width)
// scaled by `factor`: a deliberately wrong Jacobian.
class WrongColumn final : public ceres::CostFunction {
 public:
  WrongColumn(const AnalyticResiduals& r, std::size_t n, int column, double factor)
      : r_(r), n_(n), column_(column), factor_(factor) {
    mutable_parameter_block_sizes()->push_back(r.num_parameters());
    set_num_residuals(static_cast<int>(n));
  }
  bool Evaluate(double const* const* u, double* r, double** jac) const override {
    r_.evaluate(u[0], 0, n_, r, jac ? jac[0] : nullptr);
    const auto P = static_cast<std::size_t>(r_.num_parameters());
    if (jac && jac[0])
      for (std::size_t i = 0; i < n_; ++i)
        jac[0][P * i + static_cast<std::size_t>(column_)] *= factor_;
    return true;
  }

 private:
  const AnalyticResiduals& r_;
  std::size_t n_;
  int column_;
  double factor_;
};

// The GradientChecker's probe at pt of m's Jacobian on d with its column `column` scaled by
// `factor` fails, with a worst relative error above `min_error`.
void expect_wrong_jacobian_caught(const Model& m, const FitData& d, const Point& pt, double factor,
                                  double min_error, int column = 2) {
  const auto analytic = AnalyticModel::make(m);
  const Residuals r(m, *analytic, d, FitOptions{});
  const WrongColumn wrong(r.res, d.size(), column, factor);
  const std::vector<const ceres::Manifold*>* manifolds = nullptr;
  const ceres::GradientChecker checker(&wrong, manifolds, numeric_options());
  const std::vector<double> u = to_u(m, pt.params);
  const double* params[] = {u.data()};
  ceres::GradientChecker::ProbeResults results;
  EXPECT_FALSE(checker.Probe(params, 1e-6, &results)) << m.name() << ", column " << column;
  EXPECT_GT(results.maximum_relative_error, min_error) << m.name() << ", column " << column;
}

// The hand-written residuals and Jacobian of m on d (loss case lc) at pt, and the residuals
// and derivatives in u of the Jets of the model's template seeded at the same u, the
// reference (in passes of four parameters, Model::eval's Jet).
struct JetComparison {
  using J = ceres::Jet<double, 4>;
  JetComparison(const Model& model, const AnalyticModel& analytic, const FitData& data,
                const Point& pt, const LossCase& lc)
      : m(model),
        d(data),
        r(m, analytic, d, loss_options(lc)),
        u(to_u(m, pt.params)),
        P(m.num_parameters()),
        values(d.size()),
        jac(static_cast<std::size_t>(P) * d.size()),
        ref_values(d.size()),
        ref_jac(jac.size()) {
    r.res.evaluate(u.data(), 0, d.size(), values.data(), jac.data());
    for (int pass = 0; 4 * pass < P; ++pass)
      reference_pass(pass);
  }
  double derivative(std::size_t i, int j) const { return jac[at(i, j)]; }
  // The template's residual of sample i, and its derivative in u[j].
  double reference(std::size_t i) const { return ref_values[i]; }
  double reference(std::size_t i, int j) const { return ref_jac[at(i, j)]; }

  const Model& m;
  const FitData& d;
  const Residuals r;
  const std::vector<double> u;
  const int P;
  std::vector<double> values, jac, ref_values, ref_jac;

 private:
  std::size_t at(std::size_t i, int j) const {
    return static_cast<std::size_t>(P) * i + static_cast<std::size_t>(j);
  }
  // The Jets with the derivatives of parameters 4 pass to 4 pass + 3.
  void reference_pass(int pass) {
    std::vector<J> pj(static_cast<std::size_t>(P));
    for (int j = 0; j < P; ++j) {
      const auto k = static_cast<std::size_t>(j);
      pj[k] = from_unconstrained(m.parameters()[k], j / 4 == pass ? J(u[k], j % 4) : J(u[k]));
    }
    for (std::size_t i = 0; i < d.size(); ++i) {
      const J res = internal::residual(m.eval(pj.data(), d.wi[i], d.wo[i]), r.terms[i], r.o);
      ref_values[i] = res.a;
      for (int j = 4 * pass; j < std::min(P, 4 * pass + 4); ++j)
        ref_jac[at(i, j)] = res.v[j % 4];
    }
  }
};

TEST(FitterAnalytic, OnlySumsOfLambertAndBlinnPhongHaveIt) {
  EXPECT_TRUE(AnalyticModel::make(model("lambert+blinn_phong")));
  EXPECT_TRUE(AnalyticModel::make(model("lambert+blinn_phong")).value().is_lambert_blinn_phong());
  EXPECT_TRUE(AnalyticModel::make(model("blinn_phong")));
  EXPECT_FALSE(AnalyticModel::make(model("blinn_phong")).value().is_lambert_blinn_phong());
  EXPECT_TRUE(AnalyticModel::make(model("lambert+blinn_phong+blinn_phong")));
  EXPECT_FALSE(AnalyticModel::make(model("lambert+phong")));
  EXPECT_FALSE(AnalyticModel::make(model("phong")));
}

// ceres::GradientChecker (Ridders' extrapolated differences) on every parameter point and
// loss: the hand-written Jacobian in u = (ρ, k_s, log n). On the lobe's directions only: far
// from the peak a lobe of 10⁻¹² of the diffuse term has derivatives that finite differences
// cannot resolve (relative errors of 10⁻⁴ to 1 against the exact ones), so those directions
// are checked against the Jets below instead.
TEST(FitterAnalytic, GradientCheckerAcceptsTheJacobianAtHardPoints) {
  const Model m = model("lambert+blinn_phong");
  const auto analytic = AnalyticModel::make(m);
  ASSERT_TRUE(analytic);
  int probes = 0;
  for (const Point& pt : points()) {
    for (const LossCase& lc : loss_cases()) {
      const FitData d = lobe_data(m, pt.params, pt.theta_d_max_deg, lc.sigma, lc.weight, false);
      probes += probe_around(m, *analytic, d, pt, lc);
    }
  }
  EXPECT_EQ(probes, 5 * (12 * 3 + 3));
}

// A deliberately wrong Jacobian (the n-derivative without its (n + 8) · dL/dn term) is
// caught at the same precision: the check can fail.
TEST(FitterAnalytic, GradientCheckerRejectsAWrongJacobian) {
  const Model m = model("lambert+blinn_phong");
  const Point& pt = points()[1];
  expect_wrong_jacobian_caught(m, lobe_data(m, pt.params, pt.theta_d_max_deg, false, false, false),
                               pt, 0.5, 0.1);
}

// The Jets of the model's template are the reference: the same residual values to the
// last bit, the same derivatives to rounding, on every point and loss, and at directions on
// the horizon (a zero model with zero derivatives).
TEST(FitterAnalytic, AgreesWithTheJetsOfTheTemplate) {
  const Model m = model("lambert+blinn_phong");
  const auto analytic = AnalyticModel::make(m);
  double worst = 0;
  int compared = 0;
  for (const Point& pt : points()) {
    for (const LossCase& lc : loss_cases()) {
      FitData d = lobe_data(m, pt.params, pt.theta_d_max_deg, lc.sigma, lc.weight);
      add_horizon_pairs(d, lc);
      const JetComparison c(m, *analytic, d, pt, lc);
      for (std::size_t i = 0; i < d.size(); ++i) {
        ASSERT_EQ(c.values[i], c.reference(i))
            << pt.name << ", " << describe(lc) << ", sample " << i;
        ++compared;
        for (int j = 0; j < 3; ++j) {
          const double a = c.derivative(i, j), b = c.reference(i, j);
          const double err = std::abs(a - b) / (std::abs(b) + 1e-300);
          if (b != 0 || a != 0) worst = std::max(worst, err);
          EXPECT_LE(err, 1e-11) << pt.name << ", " << describe(lc) << ", sample " << i
                                << ", parameter " << j << ": " << a << " against " << b;
        }
      }
      // The horizon samples: the model is zero and so are its derivatives.
      for (std::size_t i = d.size() - 2; i < d.size(); ++i)
        for (int j = 0; j < 3; ++j)
          EXPECT_EQ(c.derivative(i, j), 0.0);
    }
  }
  EXPECT_LT(worst, 1e-11);
  EXPECT_GT(compared, 5 * 15 * 25);  // up to 24 lobe directions, 6 broad, 2 on the horizon
}

// The generic form (any sum of the two components) against the template, in double.
TEST(FitterAnalytic, GenericSumsGiveTheTemplatesValues) {
  const Model m = model("lambert+blinn_phong+blinn_phong");
  const auto analytic = AnalyticModel::make(m);
  ASSERT_TRUE(analytic);
  const std::vector<double> p = {0.2, 0.3, 50, 0.5, 3000};
  FitData d = lobe_data(model("lambert+blinn_phong"), {0.2, 0.5, 3000}, 85, false, false);
  const auto dirs = analytic->direction_terms(d, 2);
  for (std::size_t i = 0; i < d.size(); ++i) {
    EXPECT_EQ(analytic->value(p.data(), dirs[i]), m.eval(p.data(), d.wi[i], d.wo[i]));
    double g[5];
    EXPECT_EQ(analytic->value_and_gradient(p.data(), dirs[i], g),
              m.eval(p.data(), d.wi[i], d.wo[i]));
    // ∂m/∂k_s of each lobe is its value over k_s.
    const std::vector<double> only1 = {0, 1, 50, 0, 3000}, only2 = {0, 0, 50, 1, 3000};
    EXPECT_NEAR(g[1], m.eval(only1.data(), d.wi[i], d.wo[i]), 1e-12 * (1 + std::abs(g[1])));
    EXPECT_NEAR(g[3], m.eval(only2.data(), d.wi[i], d.wo[i]), 1e-12 * (1 + std::abs(g[3])));
  }
}

TEST(FitterAnalytic, SumsOfLambertAndMicrofacetLobesHaveIt) {
  for (const char* name :
       {"lambert+ggx", "lambert+ggx_schlick", "lambert+ggx_dielectric", "lambert+ggx_conductor",
        "lambert+beckmann", "lambert+beckmann_schlick", "lambert+beckmann_dielectric",
        "lambert+beckmann_conductor", "lambert+ggx_aniso", "lambert+ggx_aniso_schlick",
        "lambert+beckmann_aniso_conductor", "lambert+ward", "lambert+ward_aniso"}) {
    const auto a = AnalyticModel::make(model(name));
    ASSERT_TRUE(a) << name;
    EXPECT_TRUE(a->is_lambert_microfacet()) << name;
    EXPECT_TRUE(a->uses_microfacet()) << name;
    EXPECT_FALSE(a->is_lambert_blinn_phong()) << name;
  }
  for (const char* name :
       {"ggx", "beckmann_conductor", "lambert+ggx+ggx", "lambert+ggx_schlick+ggx",
        "lambert+beckmann+ggx_dielectric", "lambert+ggx_aniso+ggx"}) {
    const auto a = AnalyticModel::make(model(name));
    ASSERT_TRUE(a) << name;
    EXPECT_FALSE(a->is_lambert_microfacet()) << name;
    EXPECT_TRUE(a->uses_microfacet()) << name;
  }
  EXPECT_FALSE(AnalyticModel::make(model("lambert+blinn_phong"))->uses_microfacet());
  // Phong, a model with both lobe kinds, and one beyond kMaxAnalyticParameters keep the Jets.
  for (const char* name :
       {"lambert+phong", "lambert+ward+blinn_phong", "lambert+ggx+blinn_phong",
        "lambert+beckmann_schlick+blinn_phong", "lambert+ggx_aniso_conductor+ggx_conductor"})
    EXPECT_FALSE(AnalyticModel::make(model(name))) << name;
}

// A microfacet lobe of the hand-written path (the factory's name), and the Fresnel
// parameters of its points: lobe_points()[k] takes fresnel[k % size] (none: F = 1). The
// comparison with the Jets also takes `bounds`, values on the bounds of a logistic transform:
// there dp/du is 10⁻⁹ and the lobe or its Fresnel column are below what finite differences
// in u resolve.
struct LobeCase {
  std::string lobe;
  std::vector<std::vector<double>> fresnel;
  std::vector<std::vector<double>> bounds;
};

// A Gaussian lobe (Beckmann's or Ward's), whose tails fall as e^(−tan²θ_h/α²).
bool is_gaussian(const Model& m) {
  const std::string& name = m.component(m.num_components() - 1).name();
  return name.starts_with("beckmann") || name.starts_with("ward");
}

// Directions where a microfacet lobe of roughness α matters: tan θ_h = α √t for t from 0
// (the peak) to 30 for GGX (D at 1/961 of its peak) and to 4 for Beckmann and Ward (e^−4; e^−11 for
// the probes at α e^−0.5),
// difference angles from 5° to theta_d_max (89.5°: both directions grazing), with `broad` a
// few pairs far from the peak; measurements off by 2-6 %. With `stationary`, also t = 1,
// where ∂D/∂α = 0 for both distributions and the α-derivative is the masking's alone (10⁻⁷
// of its size elsewhere at small θ_d: below what finite differences resolve, so only for the
// comparison with the Jets). m is the lobe or Lambert + the lobe, p its parameters.
FitData microfacet_data(const Model& m, const std::vector<double>& p, double theta_d_max_deg,
                        bool sigma, bool weight, bool stationary = true, bool broad = true,
                        std::uint64_t seed = 5) {
  Draws u(seed);
  FitData d;
  const double alpha = p[static_cast<std::size_t>(m.offset(m.num_components() - 1) + 1)];
  std::vector<double> ts;
  const std::vector<double> all =
      is_gaussian(m) ? std::vector<double>{0.0, 0.1, 0.5, 1.0, 1.4, 2.5, 4.0}
                     : std::vector<double>{0.0, 0.1, 0.5, 1.0, 1.4, 3.0, 10.0, 30.0};
  for (double t : all)
    if (t != 1.0 || stationary) ts.push_back(t);
  add_half_angle_pairs(
      d, ts, [alpha](double t) { return std::atan(alpha * std::sqrt(t)); }, theta_d_max_deg, u);
  for (int k = 0; k < 6 && broad; ++k) {
    d.wi.push_back(direction_from_angles_deg(10 + 15.9 * k, 30 * k));
    d.wo.push_back(direction_from_angles_deg(89.5 - 12 * k, 200 + 25 * k));
  }
  add_measurements(d, m, p, sigma, weight, u);
  return d;
}

// (ρ, k_s, α) and the largest θ_d: the roughness from 0.0005 to 1, mirror-like to grazing.
const std::vector<Point>& lobe_points() {
  static const std::vector<Point> p = {
      {"near-mirror alpha=0.0005", {0.01, 0.9, 0.0005}, 60},
      {"near-mirror alpha=0.005", {0.01, 0.9, 0.005}, 60},
      {"alpha=0.005 to 89.5 deg", {0.05, 0.6, 0.005}, 89.5},
      {"plastic alpha=0.12", {0.3, 0.6, 0.12}, 85},
      {"alpha=0.2 to 89.5 deg", {0.2, 0.4, 0.2}, 89.5},
      {"rough alpha=0.8, grazing", {0.4, 0.3, 0.8}, 89.5},
      {"rough alpha=1, grazing", {0.3, 0.5, 1.0}, 89.5},
  };
  return p;
}

// An anisotropic lobe's (α_y, φ) at point k: α_y = 1.7 α_x, φ over its period (not 0,
// where the angle's u is 0 and Ridders' first step, relative to it, is too small).
std::vector<double> anisotropy(std::size_t k, double alpha_x) {
  constexpr double kAngles[] = {30, -60, 10, 90, 45, -15, 75};
  return {1.7 * alpha_x, kAngles[k % std::size(kAngles)]};
}

// The case's points: lobe_points() with, for an anisotropic lobe, its α_y and φ, and the
// Fresnel parameters `fresnel` appended, named by them.
std::vector<Point> case_points(const std::vector<std::vector<double>>& fresnel, bool aniso) {
  std::vector<Point> out = lobe_points();
  for (std::size_t k = 0; k < out.size() && aniso; ++k) {
    const std::vector<double> a = anisotropy(k, out[k].params[2]);
    out[k].params.insert(out[k].params.end(), a.begin(), a.end());
    out[k].name += ", alpha_y " + std::to_string(a[0]) + ", angle " + std::to_string(a[1]);
  }
  for (std::size_t k = 0; k < out.size() && !fresnel.empty(); ++k) {
    const std::vector<double>& f = fresnel[k % fresnel.size()];
    out[k].params.insert(out[k].params.end(), f.begin(), f.end());
    for (double v : f)
      out[k].name += ", " + std::to_string(v);
  }
  return out;
}

class MicrofacetAnalytic : public ::testing::TestWithParam<LobeCase> {
 protected:
  const Model full = model("lambert+" + GetParam().lobe);
  const Model lobe = model(GetParam().lobe);
  const bool aniso = GetParam().lobe.find("_aniso") != std::string::npos;
  const std::vector<Point> pts = case_points(GetParam().fresnel, aniso);
  // The first Fresnel parameter's index in Lambert + the lobe (P when there is none).
  const int fresnel_column =
      full.num_parameters() -
      (GetParam().fresnel.empty() ? 0 : static_cast<int>(GetParam().fresnel[0].size()));
};

// ceres::GradientChecker on every point and loss: the hand-written Jacobian in u = (ρ, k_s,
// log α, the Fresnel parameters' u; anisotropic: log α_x, log α_y, φ in degrees, then the
// Fresnel parameters'), at the truth and at other roughnesses. At α <= 0.005 the
// lobe's peak is 10⁶ times the diffuse term or more, whose column finite differences then
// cannot resolve (relative errors of 10⁻⁶ to 10⁻³ against its exact 1/π): there the checker
// sees the lobe alone (u = (k_s, log α, ...)) on the same data, and the diffuse column is
// checked against the Jets below. Beckmann's and Ward's directions far from the peak are left out
// here (a lobe of e^−100 has derivatives that finite differences cannot resolve) and checked
// against the Jets too. An anisotropic lobe's angle column: see expect_probe_passes; and
// not with the plain cosine loss on the lobe alone, whose residuals there are 3·10⁴, where
// Ridders' differences in the angle are 10⁻³ off (the Jets agree to 10⁻¹³).
TEST_P(MicrofacetAnalytic, GradientCheckerAcceptsTheJacobianAtHardPoints) {
  int probes = 0, skipped = 0;
  for (const Point& pt : pts) {
    const bool lobe_only = pt.params[2] < 0.01;
    const Model& m = lobe_only ? lobe : full;
    const auto analytic = AnalyticModel::make(m);
    ASSERT_TRUE(analytic);
    // The measurements are of the model probed, so that its residuals are clear of the
    // robust losses' kink (loss_options); for the same reason no pairs far from the peak at
    // α = 0.0005, where the lobe is far below ε and the log residual (m − f)/ε near 0.
    std::vector<double> p = pt.params;
    if (lobe_only) p.erase(p.begin());
    const bool broad = !is_gaussian(full) && pt.params[2] >= 0.001;
    // The anisotropic lobes' angle, and Ward's, with a floor (expect_probe_passes).
    const bool ward = GetParam().lobe.starts_with("ward");
    const double floor = aniso || ward ? 1e-2 : 0.0;
    for (const LossCase& lc : loss_cases()) {
      if (aniso && lobe_only && lc.loss == FitLoss::kCosineL2 && !lc.sigma) {
        skipped += 3;
        continue;
      }
      const FitData d =
          microfacet_data(m, p, pt.theta_d_max_deg, lc.sigma, lc.weight, false, broad);
      probes += probe_around(m, *analytic, d, pt, lc, lobe_only, floor);
    }
  }
  EXPECT_EQ(probes + skipped, static_cast<int>(pts.size()) * (12 * 3 + 3));
  EXPECT_LE(skipped, 3 * 2 * 3);  // the three points of α <= 0.005, two cases each
}

// A Jacobian with the α (α_x) column, the angle's, or the first Fresnel parameter's 10 % off
// is caught.
TEST_P(MicrofacetAnalytic, GradientCheckerRejectsAWrongJacobian) {
  const Point& pt = pts[4];
  const FitData d =
      microfacet_data(full, pt.params, pt.theta_d_max_deg, false, false, false, !is_gaussian(full));
  expect_wrong_jacobian_caught(full, d, pt, 1.1, 0.01);
  if (aniso) expect_wrong_jacobian_caught(full, d, pt, 1.1, 0.01, 4);
  if (fresnel_column < full.num_parameters())
    expect_wrong_jacobian_caught(full, d, pt, 1.1, 0.01, fresnel_column);
}

// The largest relative differences seen of values and derivatives.
struct Worst {
  double value = 0, derivative = 0;
  int compared = 0;
};

// Values and derivatives of the hand-written path on d against the template's (c.P
// parameters), within 10⁻¹³ and 10⁻¹¹, and the model 0 with zero derivatives on the two
// horizon samples at d's end.
void expect_agrees_with_jets(const JetComparison& c, int fresnel_column, const std::string& what,
                             Worst& worst) {
  std::vector<double> p(static_cast<std::size_t>(c.P)), dp(p.size());
  c.r.res.parameters(c.u.data(), p.data(), dp.data());
  for (std::size_t i = 0; i < c.d.size(); ++i) {
    const double mv = c.r.res.value(p.data(), i), mt = c.m.eval(p.data(), c.d.wi[i], c.d.wo[i]);
    const double verr = mv == mt ? 0.0 : std::abs(mv - mt) / (std::abs(mt) + 1e-300);
    worst.value = std::max(worst.value, verr);
    EXPECT_LE(verr, 1e-13) << what << ", sample " << i << ": " << mv << " against " << mt;
    // The Jets' own value rounds differently (a Jet divides by multiplying by the inverse).
    EXPECT_NEAR(c.values[i], c.reference(i), 1e-12 * (1 + std::abs(c.reference(i))))
        << what << ", sample " << i;
    ++worst.compared;
    for (int j = 0; j < c.P; ++j) {
      const double a = c.derivative(i, j), b = c.reference(i, j);
      // ∂r/∂log α is the lobe's slope · m times a sum of terms of order 1 that cancel
      // where ∂D/∂α = 0 (t = 1): relative to that scale, |k_s · ∂r/∂k_s|, there; likewise
      // an anisotropic lobe's α_y and angle.
      const bool roughness = j >= 2 && j < fresnel_column;
      const double scale = roughness ? std::abs(p[1] * c.derivative(i, 1)) : 0.0;
      const double err = std::abs(a - b) / (std::abs(b) + scale + 1e-300);
      if (b != 0 || a != 0) worst.derivative = std::max(worst.derivative, err);
      EXPECT_LE(err, 1e-11) << what << ", sample " << i << ", parameter " << j << ": " << a
                            << " against " << b;
    }
  }
  for (std::size_t i = c.d.size() - 2; i < c.d.size(); ++i) {
    EXPECT_EQ(c.values[i], internal::residual(0.0, c.r.terms[i], c.r.o));
    for (int j = 0; j < c.P; ++j)
      EXPECT_EQ(c.derivative(i, j), 0.0);
  }
}

// Against the Jets of cook_torrance.h's template on every point and loss, directions far
// from the peak and on the horizon included: values within 10⁻¹³ relative (the same
// formulas regrouped), derivatives to 10⁻¹¹.
TEST_P(MicrofacetAnalytic, AgreesWithTheJetsOfTheTemplate) {
  const auto analytic = AnalyticModel::make(full);
  ASSERT_TRUE(analytic);
  Worst worst;
  std::vector<Point> all = pts;
  if (!GetParam().bounds.empty()) {
    const std::vector<Point> b = case_points(GetParam().bounds, aniso);
    all.insert(all.end(), b.begin(), b.end());
  }
  for (const Point& pt : all) {
    for (const LossCase& lc : loss_cases()) {
      FitData d = microfacet_data(full, pt.params, pt.theta_d_max_deg, lc.sigma, lc.weight);
      add_horizon_pairs(d, lc);
      const JetComparison c(full, *analytic, d, pt, lc);
      expect_agrees_with_jets(c, fresnel_column, pt.name + ", " + describe(lc), worst);
    }
  }
  std::printf("%s: worst relative value difference %.3g, derivative %.3g over %d samples\n",
              full.name().c_str(), worst.value, worst.derivative, worst.compared);
  EXPECT_GT(worst.compared, static_cast<int>(all.size()) * 15 * 25);
}

// The generic form (Lambert, the lobe and a GGX lobe, in one loop) against the template: the
// values, ∂m/∂ρ = 1/π and each lobe's ∂m/∂k_s, its value over k_s.
TEST_P(MicrofacetAnalytic, GenericSumsGiveTheTemplatesValues) {
  const Model m = model("lambert+" + GetParam().lobe + "+ggx");
  const auto analytic = AnalyticModel::make(m);
  ASSERT_TRUE(analytic);
  ASSERT_FALSE(analytic->is_lambert_microfacet());
  const Point& pt = pts[3];
  std::vector<double> p = pt.params;
  p.insert(p.end(), {0.5, 0.02});
  const std::size_t second = pt.params.size();  // the GGX lobe's k_s
  const FitData d = microfacet_data(full, pt.params, 89.5, false, false);
  const auto terms = analytic->microfacet_terms(d, 2);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double mt = m.eval(p.data(), d.wi[i], d.wo[i]);
    EXPECT_NEAR(analytic->value(p.data(), terms[i]), mt, 1e-14 * mt);
    std::vector<double> g(p.size());
    EXPECT_NEAR(analytic->value_and_gradient(p.data(), terms[i], g.data()), mt, 1e-14 * mt);
    std::vector<double> only1 = p, only2 = p;
    only1[0] = only2[0] = only1[second] = only2[1] = 0;
    only1[1] = only2[second] = 1;
    EXPECT_NEAR(g[0], 1 / kPi, 1e-16);
    EXPECT_NEAR(g[1], m.eval(only1.data(), d.wi[i], d.wo[i]), 1e-13 * (1 + std::abs(g[1])));
    EXPECT_NEAR(g[second], m.eval(only2.data(), d.wi[i], d.wo[i]),
                1e-13 * (1 + std::abs(g[second])));
  }
}

// Fresnel parameters over their ranges: Schlick's f0 near 0 and 1, the dielectric's η from
// 1.05 to 4.9, the conductor's n from 0.05 to 10 and k from 0.05 to 10; and on the bounds of
// their logistic transforms f0 = 0 and 1, η = 1 (F = 0: no interface) and 5, k = 0 and 20.
// (Not f0 = 0.001 at α = 1: there one ∂r/∂log α of 10⁻⁶ of its row, where D's part and the
// masking's cancel, is beyond Ridders' differences, 2·10⁻⁶ off; the Jets agree to 10⁻¹³.)
const std::vector<std::vector<double>> kSchlick = {{0.04}, {0.001}, {0.5}, {0.999}, {0.9}, {0.2}};
const std::vector<std::vector<double>> kSchlickBounds = {{0.0}, {1.0}};
const std::vector<std::vector<double>> kDielectric = {{1.5}, {1.05}, {2.5}, {4.9}, {1.33}, {1.2}};
const std::vector<std::vector<double>> kDielectricBounds = {{1.0}, {5.0}};
const std::vector<std::vector<double>> kConductor = {{0.05, 4.0}, {10.0, 0.5}, {2.5, 3.0},
                                                     {0.2, 10.0}, {1.5, 0.1},  {0.5, 0.05}};
const std::vector<std::vector<double>> kConductorBounds = {{1.5, 0.0}, {0.05, 20.0}};

INSTANTIATE_TEST_SUITE_P(
    Lobes, MicrofacetAnalytic,
    ::testing::Values(LobeCase{"ggx", {}, {}}, LobeCase{"ggx_schlick", kSchlick, kSchlickBounds},
                      LobeCase{"ggx_dielectric", kDielectric, kDielectricBounds},
                      LobeCase{"ggx_conductor", kConductor, kConductorBounds},
                      LobeCase{"beckmann", {}, {}},
                      LobeCase{"beckmann_schlick", kSchlick, kSchlickBounds},
                      LobeCase{"beckmann_dielectric", kDielectric, kDielectricBounds},
                      LobeCase{"beckmann_conductor", kConductor, kConductorBounds},
                      LobeCase{"ggx_aniso", {}, {}},
                      LobeCase{"ggx_aniso_schlick", kSchlick, kSchlickBounds},
                      LobeCase{"ggx_aniso_dielectric", kDielectric, kDielectricBounds},
                      LobeCase{"ggx_aniso_conductor", kConductor, kConductorBounds},
                      LobeCase{"beckmann_aniso", {}, {}},
                      LobeCase{"beckmann_aniso_schlick", kSchlick, kSchlickBounds},
                      LobeCase{"beckmann_aniso_dielectric", kDielectric, kDielectricBounds},
                      LobeCase{"beckmann_aniso_conductor", kConductor, kConductorBounds},
                      LobeCase{"ward", {}, {}}, LobeCase{"ward_aniso", {}, {}}),
    [](const ::testing::TestParamInfo<LobeCase>& param) { return param.param.lobe; });

// Synthetic Lambert + Blinn-Phong data as gonio-bench-fit draws it: half uniform, half near
// the mirror direction, 1 % log-normal noise.
FitData bench_like(const Model& m, const std::vector<double>& p, std::size_t n,
                   double theta_max_deg = 85, bool sigma = false) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  FitData d;
  const double tmax = theta_max_deg * kPi / 180;
  while (d.size() < n) {
    const Vec3<double> wi =
        direction_from_angles(std::acos(1 - u(rng) * (1 - std::cos(tmax))), 2 * kPi * u(rng));
    Vec3<double> wo;
    if (u(rng) < 0.5) {
      HalfDifference hd = to_half_difference(wi, {-wi.x, -wi.y, wi.z});
      hd.theta_h += std::exp(std::log(0.05) + u(rng) * std::log(20 / 0.05)) * kPi / 180 / 2;
      wo = from_half_difference(hd).second;
    } else {
      wo = direction_from_angles(std::acos(1 - u(rng) * (1 - std::cos(tmax))), 2 * kPi * u(rng));
    }
    if (!(wo.z > std::cos(tmax)) || !(wi.z > std::cos(tmax))) continue;
    d.wi.push_back(wi);
    d.wo.push_back(wo);
    const double f = m.eval(p.data(), wi, wo) * std::exp(0.01 * g(rng));
    d.f.push_back(f);
    if (sigma) d.sigma.push_back(0.01 * f);
  }
  return d;
}

// The own LM and Ceres (unbounded, DENSE_NORMAL_CHOLESKY, the same cost function) from the
// same start: the same iterations, termination and optimum.
// The number of rejected steps seen.
int expect_lm_follows_ceres(
    const Model& m, const std::vector<std::pair<std::vector<double>, std::vector<double>>>& cases) {
  // Ceres logs each candidate step with a negative model (a NaN residual: a rejected step,
  // for it and for the LM alike); the test counts those steps instead.
  FLAGS_minloglevel = google::GLOG_ERROR;
  const auto analytic = AnalyticModel::make(m);
  int rejected = 0;
  for (const auto& [truth, start] : cases) {
    const FitData d = bench_like(m, truth, 20000);
    const Residuals r(m, *analytic, d, FitOptions{}, 2);
    const FitOptions& o = r.o;
    std::vector<double> u_lm = to_u(m, start);
    ceres::Solver::Summary lm;
    internal::solve_normal_lm(r.res, o, 2, &u_lm, &lm);

    std::vector<double> u_ceres = to_u(m, start);
    ceres::Problem problem;
    for (std::size_t b = 0; b < d.size(); b += 1024)
      problem.AddResidualBlock(
          internal::make_analytic_block_cost(r.res, b, std::min(d.size(), b + 1024)).release(),
          nullptr, u_ceres.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    so.max_num_iterations = o.max_iterations;
    so.function_tolerance = o.function_tolerance;
    so.gradient_tolerance = o.gradient_tolerance;
    so.parameter_tolerance = o.parameter_tolerance;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary cs;
    ceres::Solve(so, &problem, &cs);

    SCOPED_TRACE(::testing::Message() << m.name() << ", truth " << truth[1] << ", " << truth[2]
                                      << "\nCeres: " << cs.BriefReport() << "\nLM: " << lm.message);
    for (const ceres::IterationSummary& it : cs.iterations)
      rejected += it.step_is_successful ? 0 : 1;
    EXPECT_EQ(lm.termination_type, cs.termination_type);
    EXPECT_EQ(lm.iterations.size(), cs.iterations.size());
    EXPECT_EQ(lm.message.substr(0, 20), cs.message.substr(0, 20));
    EXPECT_NEAR(lm.initial_cost, cs.initial_cost, 1e-12 * cs.initial_cost);
    EXPECT_NEAR(lm.final_cost, cs.final_cost, 1e-12 * cs.final_cost);
    const std::size_t k = std::min(lm.iterations.size(), cs.iterations.size());
    for (std::size_t i = 0; i < k; ++i) {
      EXPECT_NEAR(lm.iterations[i].cost, cs.iterations[i].cost, 1e-9 * cs.iterations[i].cost)
          << "iteration " << i;
      EXPECT_EQ(lm.iterations[i].step_is_successful, cs.iterations[i].step_is_successful)
          << "iteration " << i;
    }
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(u_lm[static_cast<std::size_t>(j)], u_ceres[static_cast<std::size_t>(j)],
                  1e-8 * (1 + std::abs(u_ceres[static_cast<std::size_t>(j)])));
  }
  FLAGS_minloglevel = google::GLOG_INFO;
  return rejected;
}

TEST(FitterNormalLm, FollowsCeresIterationForIteration) {
  const int rejected =
      expect_lm_follows_ceres(model("lambert+blinn_phong"), {{{0.25, 0.4, 200}, {0.2, 0.5, 150}},
                                                             {{0.02, 0.8, 1e4}, {0.03, 0.5, 5e3}},
                                                             {{0.3, 0.3, 20}, {0.1, 1.0, 60}}});
  EXPECT_GT(rejected, 0);  // the rejected-step path ran and matched
}

// The same on Lambert + GGX: the bench's plastic-ggx, a near mirror, a rough surface.
TEST(FitterNormalLm, FollowsCeresIterationForIterationOnGgx) {
  expect_lm_follows_ceres(model("lambert+ggx"), {{{0.3, 0.6, 0.12}, {0.2, 0.8, 0.15}},
                                                 {{0.02, 0.8, 0.01}, {0.03, 0.5, 0.02}},
                                                 {{0.3, 0.3, 0.6}, {0.1, 1.0, 0.3}}});
}

// The own LM under `o` on n samples of the bench's plastic (Lambert + Blinn-Phong, ρ = 0.25,
// k_s = 0.4, n = 200), from u.
ceres::Solver::Summary lm_on_plastic(std::size_t n, const FitOptions& o, std::vector<double> u) {
  const Model m = model("lambert+blinn_phong");
  const auto analytic = AnalyticModel::make(m);
  const FitData d = bench_like(m, {0.25, 0.4, 200}, n);
  const Residuals r(m, *analytic, d, o);
  ceres::Solver::Summary s;
  internal::solve_normal_lm(r.res, r.o, 1, &u, &s);
  return s;
}

TEST(FitterNormalLm, SaysWhenItRanOutOfIterations) {
  FitOptions o;
  o.max_iterations = 2;
  const ceres::Solver::Summary s =
      lm_on_plastic(5000, o, to_u(model("lambert+blinn_phong"), {0.05, 2.0, 20}));
  EXPECT_EQ(s.termination_type, ceres::NO_CONVERGENCE);
  EXPECT_THAT(s.message, HasSubstr("Maximum number of iterations reached"));
  EXPECT_EQ(s.iterations.size(), 3u);  // iteration 0 and two more
  EXPECT_LT(s.final_cost, s.initial_cost);
}

TEST(FitterNormalLm, FailsOnANonFiniteStart) {
  // A negative model: log(ε + m) is NaN.
  const ceres::Solver::Summary s = lm_on_plastic(2000, FitOptions{}, {-5.0, -5.0, 1.0});
  EXPECT_EQ(s.termination_type, ceres::FAILURE);
  EXPECT_THAT(s.message, HasSubstr("evaluation failed"));
}

// Fits of d with the default options (the hand-written Jacobian and the own LM where they
// apply) and with the Jets throughout.
std::pair<Result<FitSummary>, Result<FitSummary>> fit_fast_and_with_jets(const Model& m,
                                                                         const FitData& d) {
  FitOptions jets;
  jets.analytic_derivatives = false;
  return {fit(m, d, FitOptions{}), fit(m, d, jets)};
}

// The fast fit `a` says it took the hand-written path and converged, and reaches the optimum
// and standard errors of the Jets' fit `c`, with the truth within 6 standard errors.
void expect_fast_fit_as_with_jets(const FitSummary& a, const FitSummary& c,
                                  const std::vector<double>& truth) {
  EXPECT_THAT(a.solver, HasSubstr("normal-equations Levenberg-Marquardt"));
  EXPECT_THAT(a.solver, HasSubstr("hand-written Jacobian"));
  EXPECT_THAT(c.solver, HasSubstr("Jets on all"));
  EXPECT_EQ(a.termination, "CONVERGENCE");
  EXPECT_TRUE(a.covariance_ok && c.covariance_ok);
  EXPECT_NEAR(a.final_cost, c.final_cost, 1e-10 * c.final_cost);
  for (std::size_t j = 0; j < c.params.size(); ++j) {
    EXPECT_NEAR(a.params[j], c.params[j], 1e-7 * std::abs(c.params[j])) << a.names[j];
    EXPECT_NEAR(a.stderrs[j], c.stderrs[j], 1e-5 * c.stderrs[j]) << a.names[j];
    EXPECT_NEAR(a.params[j], truth[j], 6 * a.stderrs[j]) << a.names[j];
  }
}

// Whole fits of 20 000 samples (the subset path): hand-written Jacobian with the own LM,
// hand-written Jacobian with Ceres, and the Jets with Ceres reach the same optimum, the same
// standard errors, and say which solver ran.
TEST(FitterAnalytic, FitsGiveTheSameAnswerOnEveryPath) {
  const Model m = model("lambert+blinn_phong");
  for (const auto& [truth, theta_max, sigma] :
       std::vector<std::tuple<std::vector<double>, double, bool>>{
           {{0.25, 0.4, 200}, 85, false},
           {{0.02, 0.8, 1e4}, 85, true},
           {{0.05, 0.6, 1e4}, 89.5, false}}) {
    const FitData d = bench_like(m, truth, 20000, theta_max, sigma);
    FitOptions ceres_refine;
    ceres_refine.normal_equations_refinement = false;
    const auto [a, c] = fit_fast_and_with_jets(m, d);
    const auto b = fit(m, d, ceres_refine);
    ASSERT_TRUE(a && b && c);
    SCOPED_TRACE(::testing::Message() << "truth n = " << truth[2] << "\n" << a->full_report());
    expect_fast_fit_as_with_jets(*a, *c, truth);
    EXPECT_THAT(b->solver, HasSubstr("Ceres DENSE_NORMAL_CHOLESKY, hand-written Jacobian on all"));
    EXPECT_EQ(b->termination, "CONVERGENCE");
    EXPECT_NEAR(a->initial_cost, c->initial_cost, 1e-10 * c->initial_cost);
    for (std::size_t j = 0; j < 3; ++j)
      EXPECT_NEAR(b->params[j], c->params[j], 1e-7 * c->params[j]) << a->names[j];
    EXPECT_NEAR(a->metrics.log_rmse, c->metrics.log_rmse, 1e-9 * c->metrics.log_rmse);
    EXPECT_NEAR(a->metrics.bic, c->metrics.bic, 1e-9 * std::abs(c->metrics.bic));
  }
}

// For each (truth, θ_max, σ): fits of bench-like data of `name` on the hand-written path and
// on the Jets give the same answer (expect_fast_fit_as_with_jets).
void expect_same_fits_on_both_paths(
    const std::string& name,
    const std::vector<std::tuple<std::vector<double>, double, bool>>& cases) {
  const Model m = model(name);
  for (const auto& [truth, theta_max, sigma] : cases) {
    const FitData d = bench_like(m, truth, 20000, theta_max, sigma);
    const auto [a, c] = fit_fast_and_with_jets(m, d);
    ASSERT_TRUE(a && c);
    SCOPED_TRACE(::testing::Message() << name << ", truth alpha = " << truth[2] << "\n"
                                      << a->full_report());
    expect_fast_fit_as_with_jets(*a, *c, truth);
  }
}

// Whole Lambert + GGX fits (the bench's plastic-ggx and a near mirror to 89.5°): the
// hand-written path with the own LM and the Jets reach the same optimum.
TEST(FitterAnalytic, GgxFitsGiveTheSameAnswerOnEveryPath) {
  expect_same_fits_on_both_paths("lambert+ggx", {{{0.3, 0.6, 0.12}, 85, false},
                                                 {{0.02, 0.8, 0.01}, 89.5, true},
                                                 {{0.2, 0.4, 0.5}, 89.5, false}});
}

// Whole fits of Lambert and a microfacet lobe with a Fresnel term, to 89.5° (where F and k_s
// separate): the hand-written path with the own LM and the Jets reach the same optimum.
TEST(FitterAnalytic, FresnelLobeFitsGiveTheSameAnswerOnEveryPath) {
  expect_same_fits_on_both_paths("lambert+ggx_schlick", {{{0.3, 0.6, 0.12, 0.2}, 89.5, false},
                                                         {{0.02, 0.9, 0.02, 0.6}, 89.5, true}});
  expect_same_fits_on_both_paths("lambert+beckmann_dielectric",
                                 {{{0.2, 0.8, 0.1, 1.5}, 89.5, false}});
  expect_same_fits_on_both_paths("lambert+ggx_conductor",
                                 {{{0.02, 0.9, 0.05, 0.3, 3.0}, 89.5, false}});
}

// Whole fits of Lambert and an anisotropic lobe (truth in canonical form: α_x >= α_y, the
// angle in [−90, 90)): the same on both paths.
TEST(FitterAnalytic, AnisotropicLobeFitsGiveTheSameAnswerOnEveryPath) {
  expect_same_fits_on_both_paths("lambert+ggx_aniso", {{{0.2, 0.6, 0.16, 0.08, 30}, 89.5, false}});
  expect_same_fits_on_both_paths("lambert+beckmann_aniso_schlick",
                                 {{{0.3, 0.7, 0.2, 0.1, -40, 0.3}, 89.5, false}});
}

// Whole fits of Lambert + Ward, isotropic and anisotropic: the same on both paths.
TEST(FitterAnalytic, WardFitsGiveTheSameAnswerOnEveryPath) {
  expect_same_fits_on_both_paths("lambert+ward", {{{0.3, 0.5, 0.15}, 85, false}});
  expect_same_fits_on_both_paths("lambert+ward_aniso", {{{0.2, 0.6, 0.2, 0.1, 60}, 89.5, true}});
}

}  // namespace
}  // namespace gonio::brdf
