// The data's common scale error: the residuals' slopes with respect to it.
#include "fitter_systematic.h"

#include <algorithm>

#include "fitter_parallel.h"
#include "fitter_residual.h"

namespace gonio::brdf::internal {

bool has_scale_error(const FitData& d) {
  return std::any_of(d.sigma_sys.begin(), d.sigma_sys.end(), [](double s) { return s > 0; });
}

double median_relative_scale(const FitData& d) {
  std::vector<double> u;
  u.reserve(d.sigma_sys.size());
  for (std::size_t i = 0; i < d.sigma_sys.size(); ++i)
    if (d.f[i] > 0) u.push_back(d.sigma_sys[i] / d.f[i]);
  if (u.empty()) return 0;
  const auto mid = u.begin() + static_cast<std::ptrdiff_t>(u.size() / 2);
  std::nth_element(u.begin(), mid, u.end());
  return *mid;
}

std::vector<double> scale_slopes(const Model& model, const std::vector<double>& params,
                                 const FitData& d, const FitOptions& o, int threads) {
  const std::size_t n = d.size();
  std::vector<double> m(n);
  parallel_chunks(n, 1 << 12, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i)
      m[i] = model.eval(params.data(), d.wi[i], d.wo[i]);
  });
  // The values moved by ±h·sigma_sys, their σ in proportion (the scale error scales both).
  constexpr double h = 1e-3;
  FitData moved = d;
  std::vector<double> r[2];
  for (int side = 0; side < 2; ++side) {
    const double step = side == 0 ? h : -h;
    for (std::size_t i = 0; i < n; ++i) {
      moved.f[i] = d.f[i] + step * d.sigma_sys[i];
      if (!d.sigma.empty() && d.f[i] > 0)
        moved.sigma[i] = d.sigma[i] * (1 + step * d.sigma_sys[i] / d.f[i]);
    }
    const SampleTermsVector terms = sample_terms(moved, o, threads);
    r[side].resize(n);
    parallel_chunks(n, 1 << 12, threads, [&](std::size_t, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i)
        r[side][i] = residual(m[i], terms[i], o);
    });
  }
  std::vector<double> g(n);
  for (std::size_t i = 0; i < n; ++i)
    g[i] = (r[0][i] - r[1][i]) / (2 * h);
  return g;
}

}  // namespace gonio::brdf::internal
