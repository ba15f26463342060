#include "outliers.h"

#include <algorithm>
#include <cmath>

namespace gonio::brdf::internal {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

TailCheck check_tails(const std::vector<double>& residuals, double tail_scales,
                      double tail_fraction_limit) {
  TailCheck t;
  if (residuals.empty()) return t;
  const double center = median(residuals);
  std::vector<double> dev(residuals.size());
  for (std::size_t i = 0; i < residuals.size(); ++i)
    dev[i] = std::abs(residuals[i] - center);
  // 1.4826 = 1/Φ⁻¹(3/4): the median absolute deviation of a normal is 0.6745 σ.
  t.bulk_scale = 1.4826 * median(dev);
  if (!(t.bulk_scale > 0)) return t;
  std::size_t beyond = 0;
  for (double x : dev)
    beyond += x > tail_scales * t.bulk_scale ? 1 : 0;
  t.tail_fraction = static_cast<double>(beyond) / static_cast<double>(residuals.size());
  t.heavy = t.tail_fraction > tail_fraction_limit;
  return t;
}

double robust_weight(double r, RobustLoss robust, double delta) {
  switch (robust) {
    case RobustLoss::kNone:
      return 1.0;
    case RobustLoss::kHuber:
      return std::abs(r) <= delta ? 1.0 : delta / std::abs(r);
    case RobustLoss::kCauchy:
      return 1.0 / (1.0 + (r * r) / (delta * delta));
  }
  return 1.0;
}

}  // namespace gonio::brdf::internal
