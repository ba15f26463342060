// The curvature correction of patch values: a weighted quadratic fit over the neighbouring
// patches' means, applied as M − ½ tr(Ĥ S) with its exact σ.
#include "patch_curvature.h"

#include <Eigen/Dense>
#include <cmath>

namespace gonio::calibration {
namespace {

constexpr int kTerms = 6;  // a, g_u, g_v, H_uu, H_uv, H_vv
// A correction may raise the patch's σ by at most this factor (about 1.0 on a full grid;
// an edge patch whose neighbours barely determine the curvature would gain much more).
constexpr double kMaxGain = 1.5;

// The design row of a patch with offset (du, dv) and position covariance S from the centre
// patch, all in bins: M = a + g·d + ½ dᵀH d + ½ tr(H S).
Eigen::Matrix<double, 1, kTerms> design_row(double du, double dv, double suu, double suv,
                                            double svv) {
  Eigen::Matrix<double, 1, kTerms> r;
  r << 1, du, dv, 0.5 * (du * du + suu), du * dv + suv, 0.5 * (dv * dv + svv);
  return r;
}

struct Correction {
  bool ok = false;
  double value = 0, sigma = 0;
};

// The corrected value of patch k from the usable patches within `radius` bins, or !ok.
Correction corrected(const std::vector<PatchSample>& patches,
                     const std::vector<PatchMoments>& moments, const PatchGrid& grid,
                     const std::vector<std::uint8_t>& usable, std::size_t k, int radius,
                     double bin) {
  const PatchSample& centre = patches[k];
  const PatchMoments& c = moments[k];
  std::vector<int> near;
  bool all_sigma = true;
  for (int dr = -radius; dr <= radius; ++dr) {
    for (int dc = -radius; dc <= radius; ++dc) {
      const int j = grid.at(centre.bin_col + dc, centre.bin_row + dr);
      if (j < 0 || !usable[std::size_t(j)]) continue;
      near.push_back(j);
      all_sigma = all_sigma && patches[std::size_t(j)].sigma > 0;
    }
  }
  if (near.size() < std::size_t(kTerms)) return {};
  const Eigen::Index m = Eigen::Index(near.size());
  Eigen::Matrix<double, Eigen::Dynamic, kTerms> a(m, kTerms);
  Eigen::VectorXd w(m), sigma(m);
  const double inv_bin = 1.0 / bin, inv_bin2 = inv_bin * inv_bin;
  for (Eigen::Index i = 0; i < m; ++i) {
    const std::size_t j = std::size_t(near[std::size_t(i)]);
    const PatchMoments& mj = moments[j];
    a.row(i) = design_row((mj.u - c.u) * inv_bin, (mj.v - c.v) * inv_bin, mj.suu * inv_bin2,
                          mj.suv * inv_bin2, mj.svv * inv_bin2);
    sigma(i) = patches[j].sigma;
    w(i) = all_sigma ? 1.0 / (sigma(i) * sigma(i)) : 1.0;
  }
  // Scaled so that the rank test sees the arrangement, not the weights' magnitude.
  const Eigen::VectorXd sw = (w / w.maxCoeff()).cwiseSqrt();
  const Eigen::MatrixXd aw = sw.asDiagonal() * a;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(aw, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  if (!(s(kTerms - 1) > 1e-6 * s(0))) return {};
  // The correction ½ tr(Ĥ S) = tᵀβ̂, β̂ = (AᵀWA)⁻¹AᵀW M: patch j's weight in it is
  // (A_j q) w_j with q = (AᵀWA)⁻¹ t.
  Eigen::Matrix<double, kTerms, 1> t;
  t << 0, 0, 0, 0.5 * c.suu * inv_bin2, c.suv * inv_bin2, 0.5 * c.svv * inv_bin2;
  const Eigen::VectorXd inv_s2 = s.cwiseInverse().cwiseAbs2();
  const Eigen::VectorXd q = svd.matrixV() * inv_s2.asDiagonal() * svd.matrixV().transpose() * t;
  const Eigen::VectorXd aq = (a * q).cwiseProduct(w / w.maxCoeff());
  Correction out;
  double var = 0;
  out.value = centre.brdf;
  for (Eigen::Index i = 0; i < m; ++i) {
    const std::size_t j = std::size_t(near[std::size_t(i)]);
    out.value -= aq(i) * patches[j].brdf;
    const double weight = (j == k ? 1.0 : 0.0) - aq(i);
    var += weight * weight * sigma(i) * sigma(i);
  }
  out.sigma = std::sqrt(var);
  out.ok = std::isfinite(out.value) && std::isfinite(out.sigma) &&
           std::abs(out.value - centre.brdf) <= 0.1 * std::abs(centre.brdf);
  return out;
}

}  // namespace

bool curvature_usable(const PatchSample& p, int min_pixels) {
  constexpr std::uint16_t kBiased =
      kPatchSaturated | kPatchShadowed | kPatchGrazing | kPatchTooFewPixels;
  return p.pixels >= min_pixels && (p.flags & kBiased) == 0;
}

void correct_curvature(std::vector<PatchSample>& patches, const std::vector<PatchMoments>& moments,
                       const PatchGrid& grid, int bin, int min_pixels) {
  std::vector<std::uint8_t> usable(patches.size());
  for (std::size_t k = 0; k < patches.size(); ++k)
    usable[k] = curvature_usable(patches[k], min_pixels);
  // A patch whose pixels do not spread (one pixel: bin_px 1) has nothing to correct,
  // ½ tr(Ĥ S) = 0 exactly, and needs no fit.
  const auto needs_fix = [&](std::size_t k) {
    const PatchMoments& m = moments[k];
    return usable[k] && (m.suu > 0 || m.svv > 0 || m.suv != 0);
  };
  std::vector<Correction> fixes(patches.size());
  for (std::size_t k = 0; k < patches.size(); ++k) {
    if (!needs_fix(k)) continue;
    // The neighbourhood that amplifies the noise least, if it does so by at most kMaxGain.
    // (A noise-free image, σ = 0, has no noise to amplify.)
    const double limit = kMaxGain * patches[k].sigma;
    for (const int radius : {1, 2}) {
      const Correction c = corrected(patches, moments, grid, usable, k, radius, bin);
      const bool quiet = patches[k].sigma > 0 ? c.sigma <= limit : true;
      if (c.ok && quiet && (!fixes[k].ok || c.sigma < fixes[k].sigma)) fixes[k] = c;
    }
  }
  for (std::size_t k = 0; k < patches.size(); ++k) {
    if (!needs_fix(k)) continue;
    if (!fixes[k].ok) {
      patches[k].flags |= kPatchUncorrected;
      continue;
    }
    patches[k].brdf = fixes[k].value;
    patches[k].sigma = fixes[k].sigma;
  }
}

}  // namespace gonio::calibration
