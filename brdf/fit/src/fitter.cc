#include "gonio/brdf/fitter.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <optional>
#include <thread>

#include "fitter_analytic.h"
#include "fitter_normal_lm.h"
#include "fitter_parallel.h"
#include "fitter_residual.h"
#include "fitter_starts.h"
#include "fitter_systematic.h"
#include "gonio/brdf/jet.h"
#include "gonio/brdf/parameter.h"

namespace gonio::brdf {
namespace {

using internal::AnalyticModel;
using internal::AnalyticResiduals;
using internal::generate_starts;
using internal::linear_scales;
using internal::parallel_chunks;
using internal::residual;
using internal::run_workers;
using internal::sample_terms;
using internal::SampleTerms;
using internal::SampleTermsVector;
using internal::solve_scales;
using internal::subsample;

using Clock = std::chrono::steady_clock;

// Residuals of samples [begin, end) in unconstrained variables u.
class BlockResidual {
 public:
  BlockResidual(const Model& model, const FitData& data, const SampleTermsVector& terms,
                const FitOptions& options, std::size_t begin, std::size_t end)
      : model_(model), data_(data), terms_(terms), options_(options), begin_(begin), end_(end) {}

  template <typename T>
  bool operator()(T const* const* u, T* r) const {
    const auto& specs = model_.parameters();
    std::vector<T> p(specs.size());
    for (std::size_t j = 0; j < specs.size(); ++j)
      p[j] = from_unconstrained(specs[j], u[0][j]);
    for (std::size_t i = begin_; i < end_; ++i) {
      const T m = model_.eval(p.data(), data_.wi[i], data_.wo[i]);
      r[i - begin_] = residual(m, terms_[i], options_);
    }
    return true;
  }

  // Residuals and their row-major Jacobian (end − begin) × P for P <= kJetStride: one Jet
  // pass, written straight into Ceres's buffers.
  void jacobian(const double* u, double* r, double* jac) const {
    const auto& specs = model_.parameters();
    const std::size_t P = specs.size();
    Jet p[kJetStride];
    for (std::size_t j = 0; j < P; ++j)
      p[j] = from_unconstrained(specs[j], Jet(u[j], static_cast<int>(j)));
    for (std::size_t i = begin_; i < end_; ++i) {
      const Jet res = residual(model_.eval(p, data_.wi[i], data_.wo[i]), terms_[i], options_);
      r[i - begin_] = res.a;
      double* row = jac + (i - begin_) * P;
      for (std::size_t j = 0; j < P; ++j)
        row[j] = res.v[static_cast<Eigen::Index>(j)];
    }
  }

 private:
  const Model& model_;
  const FitData& data_;
  const SampleTermsVector& terms_;
  const FitOptions& options_;
  std::size_t begin_, end_;
};

// The cost function of one block. Models with at most kJetStride parameters (one Jet pass)
// get BlockCost, which evaluates the Jets itself; that is what
// ceres::DynamicAutoDiffCostFunction does too, without its per-call copies of the
// parameters and the residuals into Jet arrays. Larger models get DynamicAutoDiffCostFunction.
class BlockCost final : public ceres::CostFunction {
 public:
  BlockCost(BlockResidual residual, int num_parameters, int num_residuals)
      : residual_(std::move(residual)) {
    mutable_parameter_block_sizes()->push_back(num_parameters);
    set_num_residuals(num_residuals);
  }
  bool Evaluate(double const* const* u, double* r, double** jacobians) const override {
    if (jacobians == nullptr || jacobians[0] == nullptr) return residual_(u, r);
    residual_.jacobian(u[0], r, jacobians[0]);
    return true;
  }

 private:
  BlockResidual residual_;
};

// One data set as the fitter's passes see it: the samples, their residual terms and, for a
// model with hand-written derivatives (fitter_analytic.h, FitOptions::analytic_derivatives),
// the per-sample direction terms and that Jacobian. Not movable: the residuals refer to it.
struct Pass {
  Pass(const Model& model_, const FitData& d_, const FitOptions& o_, int threads_)
      : model(model_), d(d_), o(o_), threads(threads_), terms(sample_terms(d_, o_, threads_)) {
    if (!o.analytic_derivatives) return;
    if (auto a = AnalyticModel::make(model)) analytic.emplace(model, *a, d, terms, o, threads);
  }
  Pass(const Pass&) = delete;
  Pass& operator=(const Pass&) = delete;

  // The model's value at sample i.
  double value(const double* p, std::size_t i) const {
    return analytic ? analytic->value(p, i) : model.eval(p, d.wi[i], d.wo[i]);
  }

  const Model& model;
  const FitData& d;
  const FitOptions& o;
  int threads;
  SampleTermsVector terms;
  std::optional<AnalyticResiduals> analytic;
};

std::unique_ptr<ceres::CostFunction> make_block_cost(const Pass& pass, std::size_t begin,
                                                     std::size_t end) {
  if (pass.analytic) return internal::make_analytic_block_cost(*pass.analytic, begin, end);
  const int P = pass.model.num_parameters();
  const int m = static_cast<int>(end - begin);
  BlockResidual residual(pass.model, pass.d, pass.terms, pass.o, begin, end);
  if (P <= kJetStride) return std::make_unique<BlockCost>(residual, P, m);
  auto cost = std::make_unique<ceres::DynamicAutoDiffCostFunction<BlockResidual, kJetStride>>(
      new BlockResidual(residual));
  cost->AddParameterBlock(P);
  cost->SetNumResiduals(m);
  return cost;
}

std::vector<double> to_u(const Model& model, const std::vector<double>& p) {
  std::vector<double> u(p.size());
  for (std::size_t j = 0; j < p.size(); ++j)
    u[j] = to_unconstrained(model.parameters()[j], p[j]);
  return u;
}
std::vector<double> from_u(const Model& model, const std::vector<double>& u) {
  std::vector<double> p(u.size());
  for (std::size_t j = 0; j < u.size(); ++j)
    p[j] = from_unconstrained(model.parameters()[j], u[j]);
  return p;
}

// ½ Σ r² at model parameters p, in parallel blocks summed in block order.
double cost_at(const Pass& pass, const std::vector<double>& p) {
  const std::size_t bs = static_cast<std::size_t>(pass.o.block_size);
  std::vector<double> partial((pass.d.size() + bs - 1) / bs, 0.0);
  parallel_chunks(pass.d.size(), bs, pass.threads,
                  [&](std::size_t b, std::size_t begin, std::size_t end) {
                    double c = 0;
                    for (std::size_t i = begin; i < end; ++i) {
                      const double r = residual(pass.value(p.data(), i), pass.terms[i], pass.o);
                      c += r * r;
                    }
                    partial[b] = c;
                  });
  const double c = std::accumulate(partial.begin(), partial.end(), 0.0);
  return std::isfinite(c) ? 0.5 * c : HUGE_VAL;
}

// The metrics of evaluate_metrics over a pass, in parallel blocks summed in block order.
FitMetrics metrics_of(const Pass& pass, const std::vector<double>& params) {
  const FitData& d = pass.d;
  const FitOptions& o = pass.o;
  FitMetrics m;
  m.n = d.size();
  const std::size_t bs = static_cast<std::size_t>(o.block_size);
  struct Sums {
    double se = 0, sl = 0, cost = 0, max_rel = 0;
  };
  std::vector<Sums> partial((d.size() + bs - 1) / bs);
  parallel_chunks(
      d.size(), bs, pass.threads, [&](std::size_t b, std::size_t begin, std::size_t end) {
        Sums s;
        for (std::size_t i = begin; i < end; ++i) {
          const double v = pass.value(params.data(), i);
          s.se += (v - d.f[i]) * (v - d.f[i]);
          const SampleTerms& t = pass.terms[i];
          const double l = std::log(o.epsilon + std::max(v, 0.0)) - t.log_f;
          s.sl += l * l;
          s.max_rel = std::max(s.max_rel, std::abs(v - d.f[i]) / (o.epsilon + d.f[i]));
          // The log loss's residual is l · w (the same log, not taken twice).
          const double r = o.loss == FitLoss::kLog && v >= 0
                               ? internal::robustify(l * t.scale, o.robust, o.robust_scale)
                               : residual(v, t, o);
          s.cost += 0.5 * r * r;
        }
        partial[b] = s;
      });
  double se = 0, sl = 0, cost = 0;
  for (const Sums& s : partial) {
    se += s.se;
    sl += s.sl;
    cost += s.cost;
    m.max_rel_err = std::max(m.max_rel_err, s.max_rel);
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, d.size()));
  m.rmse = std::sqrt(se / n);
  m.log_rmse = std::sqrt(sl / n);
  // The mean squared residual is floored at (1e-6)² (in residual units: 1e-6 in log space
  // is a relative error of 1e-4 %), below any measurement's precision: two models that both
  // fit exact data to rounding error must not be told apart by their rounding.
  m.bic = n * std::log(std::max(2 * cost / n, 1e-12)) +
          static_cast<double>(pass.model.num_parameters()) * std::log(n);
  return m;
}

// The covariance (JᵀJ)⁻¹ of the fit in unconstrained variables u, as ceres::Covariance's
// DENSE_SVD computes it (Ceres's rule for rank deficiency included: a singular value of J
// below sqrt(1e-14) of the largest), but without holding J: each thread evaluates its
// blocks' Jacobians and folds them into a P × P triangular factor R with JᵀJ = RᵀR
// (a tall-skinny QR, stacking R on each new block and factoring again), and the SVD of R
// gives J's singular values and right singular vectors. For 10⁶ samples this costs one
// Jacobian pass instead of a dense SVD of a 10⁶ × P matrix. Empty when rank-deficient or
// not finite. With `g` (one value per sample), the same pass also gives Jᵀg in *jtg.
std::vector<double> covariance_in_u(const Pass& pass, const std::vector<double>& u,
                                    const std::vector<double>* g = nullptr,
                                    std::vector<double>* jtg = nullptr) {
  const FitData& d = pass.d;
  const FitOptions& o = pass.o;
  const int threads = pass.threads;
  const int P = pass.model.num_parameters();
  const std::size_t bs = static_cast<std::size_t>(o.block_size);
  const std::size_t blocks = (d.size() + bs - 1) / bs;
  const std::size_t workers = std::clamp<std::size_t>(static_cast<std::size_t>(threads), 1, blocks);
  std::vector<Eigen::MatrixXd> partial(workers);
  std::vector<Eigen::VectorXd> partial_jtg(workers, Eigen::VectorXd::Zero(P));
  std::vector<char> finite(workers, 1);
  auto work = [&](std::size_t t) {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::MatrixXd r(0, P);
    std::vector<double> res(bs);
    RowMajor jac(static_cast<Eigen::Index>(bs), P);
    for (std::size_t b = t; b < blocks; b += workers) {  // static: the result is reproducible
      const std::size_t begin = b * bs, end = std::min(d.size(), begin + bs);
      const auto m = static_cast<Eigen::Index>(end - begin);
      const auto cost = make_block_cost(pass, begin, end);
      const double* params[] = {u.data()};
      double* jacobians[] = {jac.data()};
      if (!cost->Evaluate(params, res.data(), jacobians) || !jac.topRows(m).allFinite()) {
        finite[t] = 0;
        return;
      }
      if (g)
        partial_jtg[t] +=
            jac.topRows(m).transpose() * Eigen::Map<const Eigen::VectorXd>(g->data() + begin, m);
      Eigen::MatrixXd stacked(r.rows() + m, P);
      stacked << r, jac.topRows(m);
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stacked);
      const Eigen::Index k = std::min<Eigen::Index>(P, stacked.rows());
      r = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
    }
    partial[t] = std::move(r);
  };
  run_workers(workers, work);
  if (std::find(finite.begin(), finite.end(), 0) != finite.end()) return {};
  if (g && jtg) {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(P);
    for (const Eigen::VectorXd& b : partial_jtg)
      sum += b;
    jtg->assign(sum.data(), sum.data() + P);
  }
  Eigen::Index rows = 0;
  for (const auto& r : partial)
    rows += r.rows();
  Eigen::MatrixXd all(rows, P);
  for (Eigen::Index at = 0; const auto& r : partial) {
    all.middleRows(at, r.rows()) = r;
    at += r.rows();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(all, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (sv.size() < P || !(sv(0) > 0) || sv(P - 1) < std::sqrt(1e-14) * sv(0)) return {};
  const Eigen::MatrixXd& v = svd.matrixV();
  const Eigen::MatrixXd c = v * sv.cwiseAbs2().cwiseInverse().asDiagonal() * v.transpose();
  std::vector<double> out(static_cast<std::size_t>(P * P));
  Eigen::Map<Eigen::MatrixXd>(out.data(), P, P) = c;
  return out;
}

struct Solved {
  std::vector<double> u;
  ceres::Solver::Summary summary;
  std::string solver;  // which solver ran, for FitSummary::solver
};

// Within 1 % of the parameter's value (or 1e-9 absolute) of a bound that the fit enforces as
// a Ceres bound (see solve_from).
bool near_bound(const ParameterSpec& s, double v) {
  const double tol = 1e-2 * std::abs(v) + 1e-9;
  if (s.transform == Transform::kIdentity && s.period == 0)
    return (std::isfinite(s.lower) && v - s.lower < tol) ||
           (std::isfinite(s.upper) && s.upper - v < tol);
  if (s.transform == Transform::kLog)
    return (s.lower > 0 && v < s.lower * 1.01) || (std::isfinite(s.upper) && v > s.upper * 0.99);
  return false;
}

// Ceres ended in CONVERGENCE or NO_CONVERGENCE (FitSummary::usable, the cost aside).
bool usable(const ceres::Solver::Summary& summary) {
  return summary.termination_type == ceres::CONVERGENCE ||
         summary.termination_type == ceres::NO_CONVERGENCE;
}

// The solve ended usable and inside every bound that solve_from would have set.
bool in_domain(const Model& model, const Solved& solved) {
  if (!usable(solved.summary) || !std::isfinite(solved.summary.final_cost)) return false;
  const std::vector<double> p = from_u(model, solved.u);
  for (std::size_t j = 0; j < p.size(); ++j) {
    const ParameterSpec& s = model.parameters()[j];
    if (!std::isfinite(p[j])) return false;
    if (s.transform == Transform::kIdentity && s.period == 0 && !s.in_domain(p[j])) return false;
    if (s.transform == Transform::kLog && !s.in_domain(p[j])) return false;
  }
  return true;
}

Solved solve_from(const Pass& pass, const std::vector<double>& start,
                  bool all_of_subsampled = false, bool bounded = true) {
  const Model& model = pass.model;
  const FitData& d = pass.d;
  const FitOptions& o = pass.o;
  const int threads = pass.threads;
  Solved out;
  out.u = to_u(model, start);
  const bool cholesky = o.linear_solver == FitLinearSolver::kDenseNormalCholesky ||
                        (o.linear_solver == FitLinearSolver::kAuto && all_of_subsampled);
  if (!bounded && cholesky && pass.analytic && o.normal_equations_refinement) {
    // The unbounded refinement of the winner on all the samples: the normal equations
    // accumulated block by block, no n × P Jacobian (fitter_normal_lm.h).
    internal::solve_normal_lm(*pass.analytic, o, threads, &out.u, &out.summary);
    out.solver = internal::kNormalLmName;
    return out;
  }
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  const int P = model.num_parameters();
  for (std::size_t begin = 0; begin < d.size(); begin += static_cast<std::size_t>(o.block_size)) {
    const std::size_t end = std::min(d.size(), begin + static_cast<std::size_t>(o.block_size));
    problem.AddResidualBlock(make_block_cost(pass, begin, end).release(), nullptr, out.u.data());
  }
  const auto& specs = model.parameters();
  // The valid domain as bounds in u: directly for identity parameters (scales, which must
  // reach their lower bound), through the log for log-transformed ones (a width or an
  // exponent beyond the formula's domain overflows). Logistic ones cannot leave theirs.
  for (int j = 0; j < P && bounded; ++j) {
    const ParameterSpec& s = specs[static_cast<std::size_t>(j)];
    double* u = out.u.data();
    if (s.transform == Transform::kIdentity && s.period == 0) {
      if (std::isfinite(s.lower)) problem.SetParameterLowerBound(u, j, s.lower);
      if (std::isfinite(s.upper)) problem.SetParameterUpperBound(u, j, s.upper);
    } else if (s.transform == Transform::kLog) {
      if (s.lower > 0 && std::isfinite(s.lower))
        problem.SetParameterLowerBound(u, j, std::log(s.lower));
      if (std::isfinite(s.upper) && s.upper > 0)
        problem.SetParameterUpperBound(u, j, std::log(s.upper));
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = cholesky ? ceres::DENSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = o.function_tolerance;
  so.gradient_tolerance = o.gradient_tolerance;
  so.parameter_tolerance = o.parameter_tolerance;
  so.num_threads = threads;
  so.logging_type = ceres::SILENT;
  ceres::Solve(so, &problem, &out.summary);
  out.solver = fmt::format("Ceres {}, {}", ceres::LinearSolverTypeToString(so.linear_solver_type),
                           pass.analytic ? "hand-written Jacobian" : "Jets");
  return out;
}

std::string fmt_params(const Model& model, const std::vector<double>& p) {
  std::string s;
  for (std::size_t j = 0; j < p.size(); ++j)
    s += fmt::format("{}{}={:.6g}", j ? ", " : "", model.parameters()[j].name, p[j]);
  return s;
}

// The data fit() is given: enough samples for the model, columns of one length, and every
// value, σ, weight and direction usable (the first 20 bad rows listed).
Result<void> check_fit_data(const Model& model, const FitData& d) {
  const int P = model.num_parameters();
  if (d.size() < static_cast<std::size_t>(P) + 1)
    return make_error(ErrorCode::kInvalidArgument,
                      "{} samples for a model with {} parameters ({}): at least {} needed",
                      d.size(), P, model.name(), P + 1);
  if (d.wi.size() != d.size() || d.wo.size() != d.size() ||
      (!d.sigma.empty() && d.sigma.size() != d.size()) ||
      (!d.weight.empty() && d.weight.size() != d.size()) ||
      (!d.sigma_sys.empty() && d.sigma_sys.size() != d.size()))
    return make_error(ErrorCode::kInvalidArgument, "fit data: columns of different lengths");
  std::vector<std::size_t> bad;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const bool ok = std::isfinite(d.f[i]) && d.f[i] >= 0 && d.wi[i].z >= 0 && d.wo[i].z >= 0 &&
                    (d.sigma.empty() || (std::isfinite(d.sigma[i]) && d.sigma[i] > 0)) &&
                    (d.weight.empty() || (std::isfinite(d.weight[i]) && d.weight[i] >= 0)) &&
                    (d.sigma_sys.empty() || (std::isfinite(d.sigma_sys[i]) && d.sigma_sys[i] >= 0));
    if (!ok) bad.push_back(i);
  }
  if (bad.empty()) return {};
  std::string rows;
  for (std::size_t k = 0; k < std::min<std::size_t>(bad.size(), 20); ++k)
    rows += fmt::format("{}{}", k ? ", " : "", bad[k]);
  return make_error(ErrorCode::kInvalidArgument,
                    "fit data: {} samples with a non-finite or negative value, σ, systematic σ "
                    "or weight, "
                    "or a direction below the horizon (rows {}{})",
                    bad.size(), rows, bad.size() > 20 ? ", ..." : "");
}

// FitOptions::threads, 0 being every core.
int thread_count(const FitOptions& o) {
  return o.threads > 0 ? o.threads
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// The starting points of the multi-start search on `ps`: FitOptions::initial, or the
// model's starts, each with its linear scales solved from the data.
std::vector<std::vector<double>> starting_points(const Pass& ps) {
  const Model& model = ps.model;
  if (!ps.o.initial.empty()) return std::vector<std::vector<double>>(1, ps.o.initial);
  const std::vector<int> scales = linear_scales(model);
  std::vector<std::vector<double>> starts = generate_starts(model, scales, ps.o.starts);
  const internal::SampleValue value = [&ps](const double* q, std::size_t i) {
    return ps.value(q, i);
  };
  for (auto& p : starts)
    solve_scales(model, scales, &p, ps.d, ps.o, value);
  return starts;
}

// A summary naming the fit, with one FitStart per starting point at its cost on `ps`.
FitSummary new_summary(const Pass& ps, bool subsampled,
                       const std::vector<std::vector<double>>& starts) {
  FitSummary out;
  out.model = ps.model.name();
  out.options = ps.o;
  out.subsampled = subsampled;
  for (const auto& s : ps.model.parameters())
    out.names.push_back(s.name);
  for (const auto& p : starts) {
    FitStart s;
    s.initial = p;
    s.initial_cost = cost_at(ps, p);
    out.starts.push_back(std::move(s));
  }
  return out;
}

// The winning start and the solve that took it there.
struct Best {
  std::size_t start = 0;  // in FitSummary::starts
  ceres::Solver::Summary summary;
  std::string solver;
  double cost = HUGE_VAL;  // not finite when no refined start ended usable
};

// Refines on `ps` the FitOptions::refine starts of lowest initial cost, recording each in
// out->starts; the best is the one that ends usable at the lowest cost, else the first.
Best refine_starts(const Pass& ps, FitSummary* out) {
  std::vector<std::size_t> order(out->starts.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return out->starts[a].initial_cost < out->starts[b].initial_cost;
  });
  const std::size_t refine =
      std::min<std::size_t>(order.size(), static_cast<std::size_t>(ps.o.refine));
  Best best;
  best.start = order[0];
  for (std::size_t k = 0; k < refine; ++k) {
    FitStart& s = out->starts[order[k]];
    Solved solved = solve_from(ps, s.initial);
    s.final = from_u(ps.model, solved.u);
    s.final_cost = solved.summary.final_cost;
    s.refined = true;
    if (usable(solved.summary) && std::isfinite(s.final_cost) && s.final_cost < best.cost) {
      best.cost = s.final_cost;
      best.start = order[k];
      best.summary = solved.summary;
      best.solver = solved.solver;
    }
  }
  return best;
}

// After a search on a subset: the winner again on all the data, from where the subset left
// it. Without the bounds when it is clear of them: Ceres 2.1 evaluates the Jacobian twice
// an iteration in a bounded problem, and near the optimum the bounds do nothing. When the
// result leaves the domain after all, the bounded solve is done instead.
Result<void> refine_on_all(const Pass& all, const FitStart& win, Best* best, FitSummary* out) {
  const Model& model = all.model;
  bool clear = true;
  for (std::size_t j = 0; j < static_cast<std::size_t>(model.num_parameters()); ++j)
    clear = clear && !near_bound(model.parameters()[j], win.final[j]);
  Solved solved;
  if (clear) {
    solved = solve_from(all, win.final, true, false);
    if (!in_domain(model, solved)) solved = Solved{};
  }
  if (solved.u.empty()) solved = solve_from(all, win.final, true);
  if (!usable(solved.summary) || !std::isfinite(solved.summary.final_cost))
    return make_error(ErrorCode::kInternal,
                      "fit of {}: the refinement on all {} samples failed: {}", model.name(),
                      all.d.size(), solved.summary.message);
  best->summary = solved.summary;
  best->solver =
      fmt::format("{} on the subset, {} on all the samples", best->solver, solved.solver);
  out->params = from_u(model, solved.u);
  out->iterations += static_cast<int>(best->summary.iterations.size());
  out->initial_cost = cost_at(all, win.initial);
  out->final_cost = best->summary.final_cost;
  return {};
}

// Multimodality: a refined start at a different BRDF within 10 % of the best cost. The
// starts are compared with the winner where they all ended, on the data they were refined on
// (the subset, when subsampled): the winner's refinement on all the samples moves it to the
// optimum of other data, and comparing that with a start's end on the subset would call
// identical starts different.
void check_multimodality(const Pass& all, const FitStart& win, FitSummary* out) {
  const Model& model = all.model;
  const FitData& d = all.d;
  std::vector<double> b = win.final;
  model.canonicalize(b.data());
  for (const FitStart& s : out->starts) {
    if (!s.refined || &s == &win || !std::isfinite(s.final_cost)) continue;
    if (s.final_cost > 1.1 * win.final_cost + 1e-12) continue;
    std::vector<double> a = s.final;
    model.canonicalize(a.data());
    double worst = 0;
    for (std::size_t i = 0; i < d.size(); i += std::max<std::size_t>(1, d.size() / 2000)) {
      const double fa = model.eval(a.data(), d.wi[i], d.wo[i]);
      const double fb = model.eval(b.data(), d.wi[i], d.wo[i]);
      worst = std::max(worst, std::abs(fa - fb) / (all.o.epsilon + std::abs(fb)));
    }
    if (worst > 1e-2) {
      out->multimodal = true;
      out->multimodality = fmt::format(
          "starts disagree: cost {:.6g} at ({}) against {:.6g} at ({}); their BRDFs differ by "
          "up to {:.1f} % on the data",
          win.final_cost, fmt_params(model, b), s.final_cost, fmt_params(model, a), 100 * worst);
      break;
    }
  }
}

// d(model parameter j)/d(u_j) at u, by a central difference of the transform.
double parameter_slope(const ParameterSpec& spec, double u) {
  const double h = 1e-6 * std::max(1.0, std::abs(u));
  return (from_unconstrained(spec, u + h) - from_unconstrained(spec, u - h)) / (2 * h);
}

// The systematic and total standard errors (FitSummary::stderrs_systematic), from the
// covariance `cu` in u and Jᵀg, g = ∂r/∂s for the data's common scale error s: the linearised
// fit moves by Δu = −(JᵀJ)⁻¹ Jᵀg per unit s.
void set_systematic_errors(const Pass& all, const std::vector<double>& u,
                           const std::vector<double>& cu, const std::vector<double>& jtg,
                           FitSummary* out) {
  const int P = all.model.num_parameters();
  const Eigen::Map<const Eigen::MatrixXd> c(cu.data(), P, P);
  const Eigen::VectorXd du = -(c * Eigen::Map<const Eigen::VectorXd>(jtg.data(), P));
  out->stderrs_systematic.resize(static_cast<std::size_t>(P));
  out->stderrs_total.resize(static_cast<std::size_t>(P));
  for (int j = 0; j < P; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const double sys = std::abs(parameter_slope(all.model.parameters()[k], u[k]) * du(j));
    out->stderrs_systematic[k] = sys;
    out->stderrs_total[k] = std::hypot(out->stderrs[k], sys);
  }
  out->scale_sigma_rel = internal::median_relative_scale(all.d);
}

// The standard errors at out->params (FitOptions::compute_covariance), or why there are none.
void set_standard_errors(const Pass& all, FitSummary* out) {
  const Model& model = all.model;
  const FitOptions& o = all.o;
  const int P = model.num_parameters();
  out->stderrs.assign(static_cast<std::size_t>(P), 0.0);
  if (!o.compute_covariance) {
    out->covariance_message = "not computed";
    return;
  }
  // The covariance in u, then to model parameters through the transforms' derivatives.
  std::vector<double> u = to_u(model, out->params);
  const bool systematic = internal::has_scale_error(all.d);
  const std::vector<double> slopes =
      systematic ? internal::scale_slopes(model, out->params, all.d, o, all.threads)
                 : std::vector<double>{};
  std::vector<double> jtg;
  const std::vector<double> cu = covariance_in_u(all, u, systematic ? &slopes : nullptr, &jtg);
  if (cu.empty()) {
    out->covariance_ok = false;
    std::string why;
    for (const Degeneracy& g : out->degeneracies)
      why += (why.empty() ? "" : "; ") + g.message;
    out->covariance_message =
        "the problem is rank-deficient at the solution: standard errors are not defined" +
        (why.empty() ? std::string(" (the data do not constrain every parameter)") : ": " + why);
    return;
  }
  const bool with_sigma = o.use_sigma && !all.d.sigma.empty();
  const double dof = static_cast<double>(all.d.size()) - P;
  const double s2 = with_sigma ? 1.0 : 2 * out->final_cost / std::max(dof, 1.0);
  out->covariance_ok = true;
  for (int j = 0; j < P; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const double dp = parameter_slope(model.parameters()[k], u[k]);
    const double var = cu[static_cast<std::size_t>(j * P + j)] * s2;
    out->stderrs[k] = std::abs(dp) * std::sqrt(std::max(var, 0.0));
  }
  out->covariance_message =
      with_sigma ? "from the samples' σ" : "scaled by the residual variance (no σ given)";
  if (systematic && jtg.size() == static_cast<std::size_t>(P))
    set_systematic_errors(all, u, cu, jtg, out);
}

}  // namespace

namespace internal {

SampleTerms sample_term(double f, double sigma, double cos_i, double weight, bool use_sigma,
                        const FitOptions& o) {
  SampleTerms t;
  t.f = f;
  t.log_f = std::log(o.epsilon + f);
  t.cos_i = cos_i;
  t.scale = std::sqrt(weight);
  if (use_sigma) {
    double s = sigma;
    if (o.loss == FitLoss::kLog) s /= (o.epsilon + f);
    if (o.loss == FitLoss::kRelative) s /= (o.epsilon + f);
    t.scale /= s;  // kCosineL2 also divides by cos θ_i in the residual's factor
    if (o.loss == FitLoss::kCosineL2) t.scale /= std::max(t.cos_i, 1e-6);
  }
  return t;
}

SampleTermsVector sample_terms(const FitData& d, const FitOptions& o, int threads) {
  SampleTermsVector terms(d.size());
  const bool sigma = o.use_sigma && !d.sigma.empty();
  parallel_chunks(d.size(), 1 << 14, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      terms[i] = sample_term(d.f[i], sigma ? d.sigma[i] : 0, d.wi[i].z,
                             d.weight.empty() ? 1.0 : d.weight[i], sigma, o);
    }
  });
  return terms;
}

}  // namespace internal

FitMetrics evaluate_metrics(const Model& model, const std::vector<double>& params, const FitData& d,
                            const FitOptions& o) {
  FitOptions jets = o;
  jets.analytic_derivatives = false;  // one pass: the direction terms would not pay
  const Pass pass(model, d, jets, 1);
  return metrics_of(pass, params);
}

std::vector<double> fit_residuals(const Model& model, const std::vector<double>& params,
                                  const FitData& d, const FitOptions& o, bool robust) {
  const int threads = thread_count(o);
  const internal::SampleTermsVector terms = internal::sample_terms(d, o, threads);
  std::vector<double> r(d.size());
  parallel_chunks(d.size(), 1 << 12, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const double m = model.eval(params.data(), d.wi[i], d.wo[i]);
      r[i] = robust ? internal::residual(m, terms[i], o) : internal::raw_residual(m, terms[i], o);
    }
  });
  return r;
}

Result<FitSummary> fit(const Model& model, const FitData& d, const FitOptions& o) {
  GONIO_TRY(o.validate());
  const auto t0 = Clock::now();
  GONIO_TRY(check_fit_data(model, d));
  if (!o.initial.empty()) GONIO_TRY(model.check_parameters(o.initial));

  const int threads = thread_count(o);
  const Pass all(model, d, o, threads);
  // The multi-start search runs on `ps`: all the data, or a subset of a large set.
  const bool subsampled =
      o.start_subsample > 0 && d.size() > static_cast<std::size_t>(o.start_subsample);
  const FitData sub =
      subsampled ? subsample(d, static_cast<std::size_t>(o.start_subsample)) : FitData{};
  std::optional<Pass> sub_pass;
  if (subsampled) sub_pass.emplace(model, sub, o, threads);
  const Pass& ps = subsampled ? *sub_pass : all;

  // Starts, each with its scales solved from the data; the best are refined.
  FitSummary out = new_summary(ps, subsampled, starting_points(ps));
  Best best = refine_starts(ps, &out);
  if (!std::isfinite(best.cost))
    return make_error(ErrorCode::kInternal, "fit of {}: no start converged ({})", model.name(),
                      out.starts[best.start].refined ? "every refined start failed" : "");
  const FitStart& win = out.starts[best.start];
  out.params = win.final;
  out.iterations = static_cast<int>(best.summary.iterations.size());
  out.initial_cost = win.initial_cost;
  out.final_cost = win.final_cost;
  if (subsampled) GONIO_TRY(refine_on_all(all, win, &best, &out));
  model.canonicalize(out.params.data());
  out.termination = ceres::TerminationTypeToString(best.summary.termination_type);
  out.usable = true;
  out.message = best.summary.message;
  out.solver = best.solver;

  check_multimodality(all, win, &out);
  out.degeneracies = model.degeneracies(out.params.data());
  out.metrics = metrics_of(all, out.params);
  set_standard_errors(all, &out);
  out.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace gonio::brdf
