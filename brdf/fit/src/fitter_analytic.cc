#include "fitter_analytic.h"

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "fitter_microfacet_aniso.h"
#include "fitter_parallel.h"
#include "fitter_ward.h"
#include "gonio/brdf/fresnel.h"
#include "gonio/brdf/internal/math.h"
#include "gonio/brdf/microfacet.h"
#include "gonio/brdf/parameter.h"

namespace gonio::brdf::internal {

struct LobeFunctions {
  std::string name;  // the component's, as the factory gives it (cook_torrance.h)
  int num_parameters;
  double (*value)(const double* q, const MicrofacetTerms& t);
  double (*value_and_gradient)(const double* q, const MicrofacetTerms& t, double* g);
  // Lambert and this lobe, p = (ρ, q).
  double (*lambert_value)(const double* p, const MicrofacetTerms& t);
  double (*lambert_value_and_gradient)(const double* p, const MicrofacetTerms& t, double* g);
  // Its normal equations, [1] for the plain log loss.
  double (*lambert_normal_equations[2])(const double* p, const double* dp,
                                        const MicrofacetTerms* dirs, const SampleTerms* terms,
                                        const FitOptions& o, std::size_t begin, std::size_t end,
                                        double* jtj, double* jtr);
};

namespace {

// The microfacet lobe named as `component`, or null (the table is at the end of this file).
const LobeFunctions* find_lobe(const Component& component);

}  // namespace

std::optional<AnalyticModel> AnalyticModel::make(const Model& model) {
  if (model.num_parameters() > kMaxAnalyticParameters) return std::nullopt;
  AnalyticModel a;
  a.num_parameters_ = model.num_parameters();
  for (int c = 0; c < model.num_components(); ++c) {
    const Component& comp = model.component(c);
    if (comp.name() == "lambert" && comp.num_parameters() == 1)
      a.terms_.push_back({Kind::kLambert, model.offset(c)});
    else if (comp.name() == "blinn_phong" && comp.num_parameters() == 2)
      a.terms_.push_back({Kind::kBlinnPhong, model.offset(c)});
    // The microfacet lobes, isotropic and anisotropic, and Ward's (on the same terms).
    else if (const LobeFunctions* lobe = find_lobe(comp))
      a.terms_.push_back({Kind::kMicrofacet, model.offset(c), lobe});
    else
      return std::nullopt;
  }
  bool blinn_phong = false;
  for (const Term& t : a.terms_) {
    blinn_phong = blinn_phong || t.kind == Kind::kBlinnPhong;
    a.microfacet_ = a.microfacet_ || t.kind == Kind::kMicrofacet;
  }
  if (blinn_phong && a.microfacet_) return std::nullopt;  // one kind of per-sample terms a model
  a.lambert_blinn_phong_ = a.terms_.size() == 2 && a.terms_[0].kind == Kind::kLambert &&
                           a.terms_[1].kind == Kind::kBlinnPhong && a.terms_[1].offset == 1;
  if (a.terms_.size() == 2 && a.terms_[0].kind == Kind::kLambert &&
      a.terms_[1].kind == Kind::kMicrofacet && a.terms_[1].offset == 1)
    a.lambert_lobe_ = a.terms_[1].lobe;
  return a;
}

// As cook_torrance.h and microfacet.h compute the geometry (fitter_microfacet.h).
UninitializedVector<MicrofacetTerms> AnalyticModel::microfacet_terms(const FitData& d,
                                                                     int threads) const {
  UninitializedVector<MicrofacetTerms> out(d.size());
  parallel_chunks(d.size(), 1 << 14, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3<double>& wi = d.wi[i];
      const Vec3<double>& wo = d.wo[i];
      MicrofacetTerms& t = out[i];
      t.above = above_horizon(wi, wo) ? 1.0 : 0.0;
      if (!(t.above > 0)) {
        t = {0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0};
        continue;
      }
      const Vec3<double> h = wi + wo;
      const double hh = dot(h, h), hxy = h.x * h.x + h.y * h.y, hz2 = h.z * h.z;
      t.sin2_h = hxy / hh;
      t.cos2_h = hz2 / hh;
      const bool flat = !(hz2 > 1e-150);  // where Beckmann::d is 0
      t.tan2_h = flat ? std::numeric_limits<double>::infinity() : hxy / hz2;
      t.inv_cos4_h = flat ? 0.0 : hh * hh / (hz2 * hz2);
      t.ci = wi.z;
      t.si = wi.x * wi.x + wi.y * wi.y;
      t.co = wo.z;
      t.so = wo.x * wo.x + wo.y * wo.y;
      t.cos_d = dot(wi, h) / std::sqrt(hh);
      t.wix = wi.x;
      t.wiy = wi.y;
      t.wox = wo.x;
      t.woy = wo.y;
    }
  });
  return out;
}

UninitializedVector<DirectionTerms> AnalyticModel::direction_terms(const FitData& d,
                                                                   int threads) const {
  UninitializedVector<DirectionTerms> out(d.size());
  parallel_chunks(d.size(), 1 << 14, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3<double>& wi = d.wi[i];
      const Vec3<double>& wo = d.wo[i];
      DirectionTerms& t = out[i];
      t.above = above_horizon(wi, wo) ? 1.0 : 0.0;
      // As BlinnPhong::eval (blinn_phong.h).
      const Vec3<double> h = wi + wo;
      t.sin2_h = t.above > 0 ? (h.x * h.x + h.y * h.y) / dot(h, h) : 0.0;
      t.log1m = log1m_over(t.sin2_h);
    }
  });
  return out;
}

namespace {

// Lambert + Blinn-Phong, p = (ρ, k_s, n), as the generic loop below computes it (and as the
// templates do: 0 + ρ/π, then the lobe).
inline double lbp_value(const double* p, const DirectionTerms& t) {
  if (!(t.above > 0)) return 0.0;
  const double lobe = exp_clamped(0.5 * p[2] * t.sin2_h * t.log1m);
  return (0.0 + p[0] * kInvPi) + p[1] * (p[2] + 8.0) * (0.125 * kInvPi) * lobe;
}

inline double lbp_value_and_gradient(const double* p, const DirectionTerms& t, double* g) {
  if (!(t.above > 0)) {
    g[0] = g[1] = g[2] = 0.0;
    return 0.0;
  }
  const double ks = p[1], n = p[2];
  const double half = 0.5 * t.sin2_h * t.log1m;
  const double x = 0.5 * n * t.sin2_h * t.log1m;
  const double lobe = exp_clamped(x);
  const double dlobe = (x < kMinExponent || x > kMaxExponent) ? 0.0 : lobe * half;
  constexpr double c = 0.125 * kInvPi;
  g[0] = kInvPi;
  g[1] = (n + 8.0) * c * lobe;
  g[2] = ks * c * (lobe + (n + 8.0) * dlobe);
  return (0.0 + p[0] * kInvPi) + ks * (n + 8.0) * c * lobe;
}

// Lambert and one microfacet lobe, p = (ρ, q), as the templates sum them (0 + ρ/π, then
// the lobe).
template <typename Lobe>
double lambert_lobe_value(const double* p, const MicrofacetTerms& t) {
  if (!(t.above > 0)) return 0.0;
  return (0.0 + p[0] * kInvPi) + Lobe::value(p + 1, t);
}

template <typename Lobe>
double lambert_lobe_value_and_gradient(const double* p, const MicrofacetTerms& t, double* g) {
  if (!(t.above > 0)) {
    for (int j = 0; j <= Lobe::kNumParameters; ++j)
      g[j] = 0.0;
    return 0.0;
  }
  g[0] = kInvPi;
  return (0.0 + p[0] * kInvPi) + Lobe::value_and_gradient(p + 1, t, g + 1);
}

}  // namespace

double AnalyticModel::value(const double* p, const MicrofacetTerms& t) const {
  if (lambert_lobe_) return lambert_lobe_->lambert_value(p, t);
  if (!(t.above > 0)) return 0.0;
  double total = 0.0;
  for (const Term& term : terms_)
    total += term.kind == Kind::kLambert ? p[term.offset] * kInvPi
                                         : term.lobe->value(p + term.offset, t);
  return total;
}

double AnalyticModel::value_and_gradient(const double* p, const MicrofacetTerms& t,
                                         double* dm_dp) const {
  if (lambert_lobe_) return lambert_lobe_->lambert_value_and_gradient(p, t, dm_dp);
  for (int j = 0; j < num_parameters_; ++j)
    dm_dp[j] = 0.0;
  if (!(t.above > 0)) return 0.0;
  double total = 0.0;
  for (const Term& term : terms_) {
    if (term.kind == Kind::kLambert) {
      total += p[term.offset] * kInvPi;
      dm_dp[term.offset] = kInvPi;
    } else {
      total += term.lobe->value_and_gradient(p + term.offset, t, dm_dp + term.offset);
    }
  }
  return total;
}

double AnalyticModel::value(const double* p, const DirectionTerms& t) const {
  if (lambert_blinn_phong_) return lbp_value(p, t);
  if (!(t.above > 0)) return 0.0;
  double total = 0.0;
  for (const Term& term : terms_) {
    const double* q = p + term.offset;
    switch (term.kind) {
      case Kind::kLambert:
        total += q[0] * kInvPi;
        break;
      case Kind::kBlinnPhong: {
        const double lobe = exp_clamped(0.5 * q[1] * t.sin2_h * t.log1m);
        total += q[0] * (q[1] + 8.0) * (0.125 * kInvPi) * lobe;
        break;
      }
      case Kind::kMicrofacet:  // not with these terms (make() keeps the two apart)
        break;
    }
  }
  return total;
}

double AnalyticModel::value_and_gradient(const double* p, const DirectionTerms& t,
                                         double* dm_dp) const {
  if (lambert_blinn_phong_) return lbp_value_and_gradient(p, t, dm_dp);
  for (int j = 0; j < num_parameters_; ++j)
    dm_dp[j] = 0.0;
  if (!(t.above > 0)) return 0.0;
  double total = 0.0;
  for (const Term& term : terms_) {
    const double* q = p + term.offset;
    double* g = dm_dp + term.offset;
    switch (term.kind) {
      case Kind::kLambert:
        total += q[0] * kInvPi;
        g[0] = kInvPi;
        break;
      case Kind::kBlinnPhong: {
        const double ks = q[0], n = q[1];
        const double x = 0.5 * n * t.sin2_h * t.log1m;
        const double lobe = exp_clamped(x);
        // d lobe / dn = lobe · ½ sin²θ_h log1m inside the clamp, 0 where it is clamped.
        const double dlobe =
            (x < kMinExponent || x > kMaxExponent) ? 0.0 : lobe * (0.5 * t.sin2_h * t.log1m);
        const double c = 0.125 * kInvPi;
        total += ks * (n + 8.0) * c * lobe;
        g[0] = (n + 8.0) * c * lobe;
        g[1] = ks * c * (lobe + (n + 8.0) * dlobe);
        break;
      }
      case Kind::kMicrofacet:
        break;
    }
  }
  return total;
}

AnalyticResiduals::AnalyticResiduals(const Model& model, AnalyticModel analytic,
                                     const FitData& data, const SampleTermsVector& terms,
                                     const FitOptions& options, int threads)
    : model_(model), analytic_(std::move(analytic)), terms_(terms), options_(options) {
  if (analytic_.uses_microfacet())
    microfacet_ = analytic_.microfacet_terms(data, threads);
  else
    directions_ = analytic_.direction_terms(data, threads);
}

void AnalyticResiduals::parameters(const double* u, double* p, double* dp_du) const {
  using Jet1 = ceres::Jet<double, 1>;
  const auto& specs = model_.parameters();
  for (std::size_t j = 0; j < specs.size(); ++j) {
    switch (specs[j].transform) {
      case Transform::kIdentity:
        p[j] = u[j];
        dp_du[j] = 1.0;
        break;
      case Transform::kLog:
        p[j] = std::exp(u[j]);
        dp_du[j] = p[j];
        break;
      case Transform::kLogistic: {
        const Jet1 v = from_unconstrained(specs[j], Jet1(u[j], 0));
        p[j] = v.a;
        dp_du[j] = v.v[0];
        break;
      }
    }
  }
}

namespace {

template <typename Terms>
void evaluate_rows(const AnalyticModel& analytic, const double* p, const double* dp,
                   const Terms* dirs, const SampleTerms* terms, const FitOptions& options,
                   std::size_t begin, std::size_t end, double* r, double* jac) {
  const int P = analytic.num_parameters();
  double g[kMaxAnalyticParameters];
  for (std::size_t i = begin; i < end; ++i) {
    if (jac == nullptr) {
      r[i - begin] = residual(analytic.value(p, dirs[i]), terms[i], options);
      continue;
    }
    const double m = analytic.value_and_gradient(p, dirs[i], g);
    double slope = 0;
    r[i - begin] = residual_and_slope(m, terms[i], options, &slope);
    double* row = jac + (i - begin) * static_cast<std::size_t>(P);
    for (int j = 0; j < P; ++j)
      row[j] = slope * g[j] * dp[j];
  }
}

}  // namespace

void AnalyticResiduals::evaluate(const double* u, std::size_t begin, std::size_t end, double* r,
                                 double* jac) const {
  double p[kMaxAnalyticParameters], dp[kMaxAnalyticParameters];
  parameters(u, p, dp);
  if (analytic_.uses_microfacet())
    evaluate_rows(analytic_, p, dp, microfacet_.data(), terms_.data(), options_, begin, end, r,
                  jac);
  else
    evaluate_rows(analytic_, p, dp, directions_.data(), terms_.data(), options_, begin, end, r,
                  jac);
}

namespace {

// The normal equations of samples [begin, end) of a P-parameter model (Lambert +
// Blinn-Phong, Lambert + a microfacet lobe) whose value and gradient `f` gives, with the
// residual of the plain log loss inline when kPlainLog (FitLoss::kLog, no robust loss): the
// sizes known to the compiler.
template <int P, bool kPlainLog, typename Terms, typename F>
double normal_equations_fixed(F f, const double* p, const double* dp, const Terms* dirs,
                              const SampleTerms* terms, const FitOptions& o, std::size_t begin,
                              std::size_t end, double* jtj, double* jtr) {
  double cost = 0, a[P][P] = {}, b[P] = {};
  for (std::size_t i = begin; i < end; ++i) {
    double g[P];
    const double m = f(p, dirs[i], g);
    const SampleTerms& s = terms[i];
    double r, slope;
    if constexpr (kPlainLog) {
      r = (std::log(o.epsilon + m) - s.log_f) * s.scale;
      slope = s.scale / (o.epsilon + m);
    } else {
      r = residual_and_slope(m, s, o, &slope);
    }
    cost += r * r;
    for (int j = 0; j < P; ++j)
      g[j] *= slope * dp[j];
    for (int j = 0; j < P; ++j) {
      b[j] += g[j] * r;
      for (int k = j; k < P; ++k)
        a[j][k] += g[j] * g[k];
    }
  }
  for (int j = 0; j < P; ++j) {
    jtr[j] += b[j];
    for (int k = j; k < P; ++k)
      jtj[j + k * P] += a[j][k];
  }
  for (int j = 0; j < P; ++j)
    for (int k = j + 1; k < P; ++k)
      jtj[k + j * P] = jtj[j + k * P];
  return 0.5 * cost;
}

template <typename Terms>
double normal_equations_rows(const AnalyticModel& analytic, const double* p, const double* dp,
                             const Terms* dirs, const SampleTerms* terms, const FitOptions& options,
                             std::size_t begin, std::size_t end, double* jtj, double* jtr) {
  const int P = analytic.num_parameters();
  double g[kMaxAnalyticParameters];
  double cost = 0;
  if (jtj == nullptr) {
    for (std::size_t i = begin; i < end; ++i) {
      const double r = residual(analytic.value(p, dirs[i]), terms[i], options);
      cost += r * r;
    }
    return 0.5 * cost;
  }
  for (std::size_t i = begin; i < end; ++i) {
    const double m = analytic.value_and_gradient(p, dirs[i], g);
    double slope = 0;
    const double r = residual_and_slope(m, terms[i], options, &slope);
    cost += r * r;
    for (int j = 0; j < P; ++j)
      g[j] *= slope * dp[j];
    for (int a = 0; a < P; ++a) {
      jtr[a] += g[a] * r;
      for (int b = a; b < P; ++b)
        jtj[a + b * P] += g[a] * g[b];
    }
  }
  for (int a = 0; a < P; ++a)
    for (int b = a + 1; b < P; ++b)
      jtj[b + a * P] = jtj[a + b * P];
  return 0.5 * cost;
}

// The normal equations of Lambert + Lobe (normal_equations_fixed).
template <typename Lobe, bool kPlainLog>
double lambert_lobe_normal_equations(const double* p, const double* dp, const MicrofacetTerms* dirs,
                                     const SampleTerms* terms, const FitOptions& o,
                                     std::size_t begin, std::size_t end, double* jtj, double* jtr) {
  const auto f = [](const double* q, const MicrofacetTerms& t, double* g) {
    return lambert_lobe_value_and_gradient<Lobe>(q, t, g);
  };
  return normal_equations_fixed<1 + Lobe::kNumParameters, kPlainLog>(f, p, dp, dirs, terms, o,
                                                                     begin, end, jtj, jtr);
}

}  // namespace

namespace {

// The functions of Lobe (fitter_microfacet.h, fitter_microfacet_aniso.h), named `name`.
template <typename Lobe>
LobeFunctions lobe_functions(std::string name) {
  return {
      std::move(name),
      Lobe::kNumParameters,
      &Lobe::value,
      &Lobe::value_and_gradient,
      &lambert_lobe_value<Lobe>,
      &lambert_lobe_value_and_gradient<Lobe>,
      {&lambert_lobe_normal_equations<Lobe, false>, &lambert_lobe_normal_equations<Lobe, true>}};
}

// The isotropic and the anisotropic lobe of distribution D (microfacet.h's Ggx or Beckmann)
// and Fresnel term F (fresnel.h's policies), named as CookTorrance<D, kAnisotropic, F> names
// itself.
template <typename D, MicrofacetDistribution kD, typename F, FresnelTerm kF>
void add_lobe(std::vector<LobeFunctions>* out) {
  using Isotropic = MicrofacetLobe<kD, kF>;
  using Anisotropic = AnisotropicMicrofacetLobe<kD, kF>;
  static_assert(Isotropic::kNumParameters == 2 + F::kNumParameters);
  static_assert(Anisotropic::kNumParameters == 4 + F::kNumParameters);
  out->push_back(lobe_functions<Isotropic>(std::string(D::kName) + F::kSuffix));
  out->push_back(lobe_functions<Anisotropic>(std::string(D::kName) + "_aniso" + F::kSuffix));
}

template <typename D, MicrofacetDistribution kD>
void add_lobes(std::vector<LobeFunctions>* out) {
  add_lobe<D, kD, NoFresnel, FresnelTerm::kNone>(out);
  add_lobe<D, kD, SchlickFresnel, FresnelTerm::kSchlick>(out);
  add_lobe<D, kD, DielectricFresnel, FresnelTerm::kDielectric>(out);
  add_lobe<D, kD, ConductorFresnel, FresnelTerm::kConductor>(out);
}

const LobeFunctions* find_lobe(const Component& component) {
  static const std::vector<LobeFunctions> lobes = [] {
    std::vector<LobeFunctions> out;
    add_lobes<Ggx, MicrofacetDistribution::kGgx>(&out);
    add_lobes<Beckmann, MicrofacetDistribution::kBeckmann>(&out);
    out.push_back(lobe_functions<WardLobe<false>>("ward"));
    out.push_back(lobe_functions<WardLobe<true>>("ward_aniso"));
    return out;
  }();
  for (const LobeFunctions& lobe : lobes)
    if (component.name() == lobe.name && component.num_parameters() == lobe.num_parameters)
      return &lobe;
  return nullptr;
}

}  // namespace

double AnalyticResiduals::normal_equations(const double* u, std::size_t begin, std::size_t end,
                                           double* jtj, double* jtr) const {
  double p[kMaxAnalyticParameters], dp[kMaxAnalyticParameters];
  parameters(u, p, dp);
  const bool plain_log = options_.loss == FitLoss::kLog && options_.robust == RobustLoss::kNone;
  if (analytic_.is_lambert_blinn_phong() && jtj != nullptr) {
    const auto f = [](const double* q, const DirectionTerms& t, double* g) {
      return lbp_value_and_gradient(q, t, g);
    };
    return plain_log ? normal_equations_fixed<3, true>(f, p, dp, directions_.data(), terms_.data(),
                                                       options_, begin, end, jtj, jtr)
                     : normal_equations_fixed<3, false>(f, p, dp, directions_.data(), terms_.data(),
                                                        options_, begin, end, jtj, jtr);
  }
  if (analytic_.is_lambert_microfacet() && jtj != nullptr)
    return analytic_.lambert_lobe()->lambert_normal_equations[plain_log ? 1 : 0](
        p, dp, microfacet_.data(), terms_.data(), options_, begin, end, jtj, jtr);
  if (analytic_.uses_microfacet())
    return normal_equations_rows(analytic_, p, dp, microfacet_.data(), terms_.data(), options_,
                                 begin, end, jtj, jtr);
  return normal_equations_rows(analytic_, p, dp, directions_.data(), terms_.data(), options_, begin,
                               end, jtj, jtr);
}

namespace {

class AnalyticBlockCost final : public ceres::CostFunction {
 public:
  AnalyticBlockCost(const AnalyticResiduals& residuals, std::size_t begin, std::size_t end)
      : residuals_(residuals), begin_(begin), end_(end) {
    mutable_parameter_block_sizes()->push_back(residuals.num_parameters());
    set_num_residuals(static_cast<int>(end - begin));
  }
  bool Evaluate(double const* const* u, double* r, double** jacobians) const override {
    residuals_.evaluate(u[0], begin_, end_, r, jacobians != nullptr ? jacobians[0] : nullptr);
    return true;
  }

 private:
  const AnalyticResiduals& residuals_;
  std::size_t begin_, end_;
};

}  // namespace

std::unique_ptr<ceres::CostFunction> make_analytic_block_cost(const AnalyticResiduals& residuals,
                                                              std::size_t begin, std::size_t end) {
  return std::make_unique<AnalyticBlockCost>(residuals, begin, end);
}

}  // namespace gonio::brdf::internal
