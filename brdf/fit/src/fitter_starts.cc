#include "fitter_starts.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "cross_validation.h"
#include "gonio/brdf/parameter.h"

namespace gonio::brdf::internal {
namespace {

// Non-negative least squares min |A x − b|, x ≥ 0 (Lawson and Hanson 1974, ch. 23), for
// the handful of component scales.
Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const Eigen::Index n = A.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> passive(static_cast<std::size_t>(n), false);
  for (int outer = 0; outer < 3 * n + 3; ++outer) {
    const Eigen::VectorXd w = A.transpose() * (b - A * x);
    Eigen::Index best = -1;
    double wmax = 1e-12 * (1 + w.cwiseAbs().maxCoeff());
    for (Eigen::Index j = 0; j < n; ++j)
      if (!passive[static_cast<std::size_t>(j)] && w(j) > wmax) {
        wmax = w(j);
        best = j;
      }
    if (best < 0) break;
    passive[static_cast<std::size_t>(best)] = true;
    for (int inner = 0; inner < 3 * n + 3; ++inner) {
      std::vector<Eigen::Index> idx;
      for (Eigen::Index j = 0; j < n; ++j)
        if (passive[static_cast<std::size_t>(j)]) idx.push_back(j);
      Eigen::MatrixXd Ap(A.rows(), static_cast<Eigen::Index>(idx.size()));
      for (std::size_t k = 0; k < idx.size(); ++k)
        Ap.col(static_cast<Eigen::Index>(k)) = A.col(idx[k]);
      const Eigen::VectorXd z = Ap.colPivHouseholderQr().solve(b);
      bool feasible = true;
      for (Eigen::Index k = 0; k < z.size(); ++k)
        feasible = feasible && z(k) > 0;
      if (feasible) {
        x.setZero();
        for (std::size_t k = 0; k < idx.size(); ++k)
          x(idx[k]) = z(static_cast<Eigen::Index>(k));
        break;
      }
      double alpha = 1;
      for (std::size_t k = 0; k < idx.size(); ++k) {
        const double zk = z(static_cast<Eigen::Index>(k)), xk = x(idx[k]);
        if (zk <= 0 && xk - zk > 0) alpha = std::min(alpha, xk / (xk - zk));
      }
      for (std::size_t k = 0; k < idx.size(); ++k) {
        const double zk = z(static_cast<Eigen::Index>(k));
        x(idx[k]) += alpha * (zk - x(idx[k]));
        if (x(idx[k]) <= 1e-15) {
          x(idx[k]) = 0;
          passive[static_cast<std::size_t>(idx[k])] = false;
        }
      }
    }
  }
  return x;
}

}  // namespace

// A parameter is a component's linear scale when doubling it doubles the component
// everywhere (checked at a few directions) and zero makes it vanish.
std::vector<int> linear_scales(const Model& model) {
  std::vector<int> scales(static_cast<std::size_t>(model.num_components()), -1);
  const std::vector<double> p0 = model.default_parameters();
  const Vec3<double> dirs[][2] = {
      {direction_from_angles_deg(10, 0), direction_from_angles_deg(20, 180)},
      {direction_from_angles_deg(45, 30), direction_from_angles_deg(45, 210)},
      {direction_from_angles_deg(60, 0), direction_from_angles_deg(30, 90)},
      {direction_from_angles_deg(5, 0), direction_from_angles_deg(5, 180)},
      {direction_from_angles_deg(70, 10), direction_from_angles_deg(70, 190)},
  };
  for (int c = 0; c < model.num_components(); ++c) {
    const Component& comp = model.component(c);
    const auto& specs = comp.parameters();
    const double* base = p0.data() + model.offset(c);
    for (int j = 0; j < comp.num_parameters(); ++j) {
      const ParameterSpec& s = specs[static_cast<std::size_t>(j)];
      if (s.transform != Transform::kIdentity || s.period > 0 || s.lower != 0.0) continue;
      std::vector<double> p(base, base + comp.num_parameters());
      const double v = p[static_cast<std::size_t>(j)] > 0 ? p[static_cast<std::size_t>(j)] : 0.5;
      bool linear = true, nonzero = false;
      for (const auto& d : dirs) {
        p[static_cast<std::size_t>(j)] = v;
        const double f1 = comp.eval(p.data(), d[0], d[1]);
        p[static_cast<std::size_t>(j)] = 2 * v;
        const double f2 = comp.eval(p.data(), d[0], d[1]);
        p[static_cast<std::size_t>(j)] = 0;
        const double f0 = comp.eval(p.data(), d[0], d[1]);
        nonzero = nonzero || f1 > 0;
        if (std::abs(f2 - 2 * f1) > 1e-9 * std::abs(f1) + 1e-300 || f0 != 0) linear = false;
      }
      if (linear && nonzero) {
        scales[static_cast<std::size_t>(c)] = model.offset(c) + j;
        break;
      }
    }
  }
  return scales;
}

// Sets the linear scales of `p` from the data (weighted relative least squares on a
// subsample), keeping the other parameters.
void solve_scales(const Model& model, const std::vector<int>& scales, std::vector<double>* p,
                  const FitData& d, const FitOptions& o, const SampleValue& value) {
  auto eval = [&](const double* q, std::size_t i) {
    return value ? value(q, i) : model.eval(q, d.wi[i], d.wo[i]);
  };
  std::vector<int> cols;
  for (int s : scales)
    if (s >= 0) cols.push_back(s);
  if (cols.empty()) return;
  const std::size_t stride = std::max<std::size_t>(1, d.size() / 4000);
  const std::size_t rows = (d.size() + stride - 1) / stride;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols.size()));
  Eigen::VectorXd b(static_cast<Eigen::Index>(rows));
  // The rest of the model (components without a scale) is subtracted from the data.
  std::vector<double> q = *p;
  for (int s : cols)
    q[static_cast<std::size_t>(s)] = 0;
  std::vector<double> e = q;
  for (std::size_t r = 0, i = 0; i < d.size(); i += stride, ++r) {
    const double w = 1.0 / (o.epsilon + d.f[i]);
    const double rest = eval(q.data(), i);
    b(static_cast<Eigen::Index>(r)) = w * (d.f[i] - rest);
    for (std::size_t k = 0; k < cols.size(); ++k) {
      e[static_cast<std::size_t>(cols[k])] = 1;  // q with this one scale at 1
      A(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k)) =
          w * (eval(e.data(), i) - rest);
      e[static_cast<std::size_t>(cols[k])] = 0;
    }
  }
  const Eigen::VectorXd x = nnls(A, b);
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const ParameterSpec& s = model.parameters()[static_cast<std::size_t>(cols[k])];
    // Strictly inside the domain: a start exactly at a bound has no gradient to leave it.
    const double lo = s.lower + 1e-6 * (std::isfinite(s.upper) ? s.upper - s.lower : 1.0);
    double v = std::max(x(static_cast<Eigen::Index>(k)), lo);
    if (std::isfinite(s.upper)) v = std::min(v, s.upper);
    (*p)[static_cast<std::size_t>(cols[k])] = std::isfinite(v) ? v : s.default_value;
  }
}

// Starting points: the nonlinear parameters spread over their domains, deterministically.
std::vector<std::vector<double>> generate_starts(const Model& model, const std::vector<int>& scales,
                                                 int count) {
  const auto& specs = model.parameters();
  const std::vector<double> p0 = model.default_parameters();
  std::vector<std::vector<double>> starts;
  for (int k = 0; k < count; ++k) {
    std::vector<double> p = p0;
    // A low-discrepancy position per parameter (golden-ratio sequence, shifted per index).
    for (std::size_t j = 0; j < specs.size(); ++j) {
      if (std::find(scales.begin(), scales.end(), static_cast<int>(j)) != scales.end()) continue;
      const ParameterSpec& s = specs[j];
      const double t =
          k == 0 ? 0.5
                 : std::fmod(0.5 + (k * 0.6180339887498949) + 0.37 * static_cast<double>(j), 1.0);
      switch (s.transform) {
        case Transform::kLog: {
          // Widths and exponents over 2.5 decades either side of the default.
          const double d = s.default_value > 0 ? s.default_value : 1.0;
          double v = d * std::pow(10.0, 5.0 * (t - 0.5));
          if (std::isfinite(s.lower)) v = std::max(v, s.lower * 1.0001 + 1e-300);
          if (std::isfinite(s.upper)) v = std::min(v, s.upper * 0.9999);
          p[j] = v;
          break;
        }
        case Transform::kLogistic:
          p[j] = s.lower + (0.05 + 0.9 * t) * (s.upper - s.lower);
          break;
        case Transform::kIdentity:
          if (s.period > 0) p[j] = s.default_value + t * s.period * 0.5;
          break;
      }
    }
    starts.push_back(std::move(p));
  }
  return starts;
}

// A fixed pseudo-random subset of `m` samples in their original order (selection sampling,
// so that no ordering of the data, such as a sweep's, aliases with a stride).
FitData subsample(const FitData& d, std::size_t m) {
  return take(d, subset_indices(d.size(), m, 0x5eed));
}

}  // namespace gonio::brdf::internal
