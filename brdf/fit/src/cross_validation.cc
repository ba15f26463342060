#include "cross_validation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <unordered_set>

namespace gonio::brdf::internal {
namespace {

// SplitMix64's finaliser (Steele, Lea and Flood 2014): cells that are neighbours land in
// unrelated folds.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t cell_of(const Vec3<double>& w, double cell) {
  const auto ix = static_cast<std::int64_t>(std::floor(w.x / cell));
  const auto iy = static_cast<std::int64_t>(std::floor(w.y / cell));
  return mix(static_cast<std::uint64_t>(ix) * 0x100000001b3ULL ^ static_cast<std::uint64_t>(iy));
}

}  // namespace

FitData take(const FitData& d, const std::vector<std::size_t>& indices) {
  FitData s;
  s.wi.reserve(indices.size());
  s.wo.reserve(indices.size());
  s.f.reserve(indices.size());
  for (std::size_t i : indices) {
    s.wi.push_back(d.wi[i]);
    s.wo.push_back(d.wo[i]);
    s.f.push_back(d.f[i]);
    if (!d.sigma.empty()) s.sigma.push_back(d.sigma[i]);
    if (!d.weight.empty()) s.weight.push_back(d.weight[i]);
    if (!d.sigma_sys.empty()) s.sigma_sys.push_back(d.sigma_sys[i]);
  }
  return s;
}

std::vector<std::size_t> subset_indices(std::size_t n, std::size_t m, std::uint64_t seed) {
  std::vector<std::size_t> out;
  if (m == 0 || m >= n) {
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out[i] = i;
    return out;
  }
  // Knuth's algorithm S (TAOCP vol. 2, 3.4.2): in order, each with probability (still
  // needed) / (still left).
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  out.reserve(m);
  for (std::size_t i = 0; i < n && out.size() < m; ++i)
    if (u(rng) * static_cast<double>(n - i) < static_cast<double>(m - out.size())) out.push_back(i);
  return out;
}

std::vector<int> direction_folds(const FitData& d, int folds, double cell_deg) {
  const double cell = cell_deg * std::numbers::pi / 180.0;
  std::vector<std::uint64_t> cells(d.size());
  std::unordered_set<std::uint64_t> distinct;
  for (std::size_t i = 0; i < d.size(); ++i) {
    cells[i] = cell_of(d.wi[i], cell);
    distinct.insert(cells[i]);
  }
  std::vector<int> fold(d.size());
  const bool by_cell = distinct.size() >= 2 * static_cast<std::size_t>(folds);
  for (std::size_t i = 0; i < d.size(); ++i)
    fold[i] = static_cast<int>((by_cell ? cells[i] : mix(i)) % static_cast<std::uint64_t>(folds));
  return fold;
}

Result<CrossValidation> cross_validate(const Model& model, const std::vector<double>& start,
                                       const FitData& d, const std::vector<int>& fold_of, int folds,
                                       const FitOptions& options, int* fits) {
  FitOptions o = options;
  o.initial = start;
  o.starts = 1;
  o.refine = 1;
  o.start_subsample = 0;
  o.compute_covariance = false;
  const bool robust = o.robust != RobustLoss::kNone;
  CrossValidation cv;
  cv.losses.assign(d.size(), 0.0);
  double insample = 0, log_sq = 0;
  std::size_t trained = 0;
  for (int k = 0; k < folds; ++k) {
    std::vector<std::size_t> train, test;
    for (std::size_t i = 0; i < d.size(); ++i)
      (fold_of[i] == k ? test : train).push_back(i);
    if (test.empty()) continue;
    const FitData tr = take(d, train), te = take(d, test);
    auto s = fit(model, tr, o);
    ++*fits;
    if (!s)
      return make_error(std::move(s.error()).with_context(
          fmt::format("cross-validation fold {} of {}", k + 1, folds)));
    insample += 2 * s->final_cost;
    trained += tr.size();
    const std::vector<double> r = fit_residuals(model, s->params, te, o, robust);
    for (std::size_t j = 0; j < test.size(); ++j) {
      cv.losses[test[j]] = r[j] * r[j];
      const double m = model.eval(s->params.data(), te.wi[j], te.wo[j]);
      const double e = std::log(o.epsilon + m) - std::log(o.epsilon + te.f[j]);
      log_sq += e * e;
    }
  }
  const double n = static_cast<double>(d.size());
  double sum = 0, sum2 = 0;
  for (double l : cv.losses) {
    sum += l;
    sum2 += l * l;
  }
  cv.heldout = sum / n;
  cv.heldout_se = std::sqrt(std::max(sum2 / n - cv.heldout * cv.heldout, 0.0) / n);
  cv.insample = trained > 0 ? insample / static_cast<double>(trained) : 0.0;
  cv.heldout_log_rmse = std::sqrt(log_sq / n);
  return cv;
}

PairedDifference paired_difference(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n == 0) return {};
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = std::max(a[i], kLossFloor) - std::max(b[i], kLossFloor);
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / static_cast<double>(n);
  const double var = std::max(sum2 / static_cast<double>(n) - mean * mean, 0.0);
  return {mean, std::sqrt(var / static_cast<double>(n))};
}

}  // namespace gonio::brdf::internal
