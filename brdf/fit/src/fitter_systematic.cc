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
  // Each value moved by ±h·sigma_sys, its σ in proportion (the scale error scales both).
  constexpr double h = 1e-3;
  const bool use_sigma = o.use_sigma && !d.sigma.empty();
  std::vector<double> g(d.size());
  parallel_chunks(d.size(), 1 << 12, threads, [&](std::size_t, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const double m = model.eval(params.data(), d.wi[i], d.wo[i]);
      const double weight = d.weight.empty() ? 1.0 : d.weight[i];
      double r[2];
      for (int side = 0; side < 2; ++side) {
        const double step = side == 0 ? h : -h;
        const double f = d.f[i] + step * d.sigma_sys[i];
        double sigma = 0;
        if (!d.sigma.empty())
          sigma = d.f[i] > 0 ? d.sigma[i] * (1 + step * d.sigma_sys[i] / d.f[i]) : d.sigma[i];
        r[side] = residual(m, sample_term(f, sigma, d.wi[i].z, weight, use_sigma, o), o);
      }
      g[i] = (r[0] - r[1]) / (2 * h);
    }
  });
  return g;
}

}  // namespace gonio::brdf::internal
