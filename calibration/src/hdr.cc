// The HDR merge: see hdr.h for the formula and the rules for which exposures a pixel uses.
#include "gonio/calibration/hdr.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include "exposure_checks.h"

namespace gonio::calibration {
namespace {

constexpr int kMaxLitExposures = 32;
// The range of an exposure's light t · monitor (s·A) that the merge takes.
constexpr double kMinLight = 1e-30;
constexpr double kMaxLight = 1e30;

// What the per-pixel loop needs of one lit exposure, precomputed.
struct ExposureTerms {
  const std::uint16_t* raw = nullptr;
  const float* dark_pixels = nullptr;  // per-pixel dark (dark frames or the offset map)
  double dark_offset = 0;              // added to dark_pixels[i], or the whole dark alone
  double tm = 0;                       // t · monitor
  double inv_tm = 0;
  double var_dark_temporal = 0;  // σ²_dark(t): read, quantisation, dark shot
  double var_dark_estimate = 0;  // the dark estimate's own variance
  double floor_dn = 0;           // noise_floor_sigma · σ_dark(t)
  double exposure_s = 0;
};

// What the per-pixel merge needs besides the frames: the lit exposures, most light first
// (t · monitor), and the calibration's constants.
struct MergeConstants {
  std::vector<ExposureTerms> terms;
  double sat = 0;      // the saturation level, DN
  double inv_k = 0;    // 1/K, DN/e⁻
  double margin2 = 0;  // saturation_margin_sigma²
  int iterations = 0;
};

// The calibration must have been measured: K, the saturation level and σ²_dark(0) > 0.
Result<void> check_calibration(const SensorCalibration& cal) {
  if (!(cal.conversion_gain_e_per_dn.value > 0) || !std::isfinite(cal.saturation_dn.value)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "HDR merge: the sensor calibration has conversion gain {} e⁻/DN and "
                      "saturation {} DN; it has not been measured",
                      cal.conversion_gain_e_per_dn.value, cal.saturation_dn.value);
  }
  if (!(cal.dark.variance_at_zero_dn2.value > 0) ||
      !std::isfinite(cal.dark.variance_at_zero_dn2.value)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "HDR merge: the sensor calibration's dark variance at zero exposure is {} "
                      "DN²; the noise model needs it positive",
                      cal.dark.variance_at_zero_dn2.value);
  }
  return {};
}

// Every exposure validated against the first and against the calibration; the indices of
// the lit ones (1 … kMaxLitExposures of them).
Result<std::vector<std::size_t>> lit_exposures(std::span<const Exposure> exposures,
                                               const SensorCalibration& cal) {
  FrameMetadata cal_meta = exposures[0].frame.meta;
  cal_meta.format = cal.format;
  cal_meta.gain_db = cal.gain_db;
  cal_meta.black_level = cal.black_level;
  std::vector<std::size_t> lit;
  for (std::size_t i = 0; i < exposures.size(); ++i) {
    const Exposure& e = exposures[i];
    const std::string what = fmt::format("HDR merge: exposure {}", i);
    GONIO_TRY(detail::check_exposure(e, what, !e.dark));
    GONIO_TRY(
        detail::check_same_settings(exposures[0].frame.meta, "exposure 0", e.frame.meta, what));
    GONIO_TRY(
        detail::check_same_settings(cal_meta, "the sensor calibration", e.frame.meta, what, false));
    // The merge's weights (t·m)²/σ² and estimates y/(t·m) must stay finite (hdr.cc's blocks
    // rely on it): far beyond any instrument's range either way.
    const double tm = e.exposure_s() * e.monitor_a;
    if (!e.dark && !(tm >= kMinLight && tm <= kMaxLight)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: exposure {} s at a monitor reading of {} A: their product {} s·A "
                        "is outside {} … {} s·A",
                        what, e.exposure_s(), e.monitor_a, tm, kMinLight, kMaxLight);
    }
    if (!e.dark) lit.push_back(i);
  }
  if (lit.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "HDR merge: all {} exposures are dark frames; nothing to merge",
                      exposures.size());
  }
  if (lit.size() > kMaxLitExposures) {
    return make_error(ErrorCode::kInvalidArgument, "HDR merge: {} lit exposures; at most {}",
                      lit.size(), kMaxLitExposures);
  }
  return lit;
}

// The offset map over the exposures' ROI: the map itself when it covers just that, else the
// ROI's part of it (a target's sample region inside the full-sensor map), copied into
// `part`; nullptr without a map.
Result<const float*> offset_map_over(const DarkModel& dm, const Roi& roi,
                                     std::vector<float>& part) {
  if (dm.offset_map.empty()) return nullptr;
  const bool inside = roi.x >= dm.roi.x && roi.y >= dm.roi.y &&
                      roi.x + roi.width <= dm.roi.x + dm.roi.width &&
                      roi.y + roi.height <= dm.roi.y + dm.roi.height;
  if (!inside) {
    return make_error(ErrorCode::kInvalidArgument,
                      "HDR merge: the dark model's offset map covers {}×{} at ({}, {}), not the "
                      "exposures' {}×{} at ({}, {})",
                      dm.roi.width, dm.roi.height, dm.roi.x, dm.roi.y, roi.width, roi.height, roi.x,
                      roi.y);
  }
  if (dm.roi == roi) return dm.offset_map.data();
  part.resize(std::size_t(roi.width) * std::size_t(roi.height));
  for (int y = 0; y < roi.height; ++y) {
    const float* from = dm.offset_map.data() +
                        std::size_t(roi.y - dm.roi.y + y) * std::size_t(dm.roi.width) +
                        std::size_t(roi.x - dm.roi.x);
    std::copy(from, from + roi.width, part.begin() + std::size_t(y) * std::size_t(roi.width));
  }
  return part.data();
}

// The per-pixel mean of the dark frames `darks` of `exposures`.
std::vector<float> mean_of(std::span<const Exposure> exposures,
                           const std::vector<std::size_t>& darks, std::size_t npx) {
  std::vector<float> mean(npx, 0.0f);
  for (std::size_t k = 0; k < npx; ++k) {
    double s = 0;
    for (const std::size_t j : darks)
      s += exposures[j].frame.pixels[k];
    mean[k] = float(s / double(darks.size()));
  }
  return mean;
}

// Per lit exposure: its dark estimate and the constants of its variance, most light first
// (t · monitor): the first estimate is the longest unsaturated exposure's, and a pixel
// saturated in one exposure is saturated in every one with more. The dark frames' means
// are kept in `dark_means`, which the terms point into.
std::vector<ExposureTerms> exposure_terms(std::span<const Exposure> exposures,
                                          const std::vector<std::size_t>& lit, const DarkModel& dm,
                                          const float* offset_map, const MergeOptions& options,
                                          std::vector<std::vector<float>>& dark_means) {
  const Roi& roi = exposures[0].frame.meta.roi;
  const std::size_t npx = std::size_t(roi.width) * std::size_t(roi.height);
  dark_means.reserve(lit.size());
  std::vector<ExposureTerms> terms;
  for (const std::size_t i : lit) {
    const Exposure& e = exposures[i];
    ExposureTerms t;
    t.raw = e.frame.pixels.data();
    t.exposure_s = e.exposure_s();
    t.tm = t.exposure_s * e.monitor_a;
    t.inv_tm = 1 / t.tm;
    t.var_dark_temporal = dm.temporal_variance_dn2(t.exposure_s);
    t.floor_dn = options.noise_floor_sigma * std::sqrt(t.var_dark_temporal);
    std::vector<std::size_t> darks;
    if (options.use_dark_frames) {
      for (std::size_t j = 0; j < exposures.size(); ++j) {
        if (exposures[j].dark && exposures[j].frame.meta.exposure_us == e.frame.meta.exposure_us)
          darks.push_back(j);
      }
    }
    if (!darks.empty()) {
      dark_means.push_back(mean_of(exposures, darks, npx));
      t.dark_pixels = dark_means.back().data();
      t.var_dark_estimate = t.var_dark_temporal / double(darks.size());
    } else if (offset_map != nullptr) {
      t.dark_pixels = offset_map;
      t.dark_offset = dm.rate_dn_per_s.value * t.exposure_s;
      t.var_dark_estimate = dm.dark_estimate_variance_dn2(t.exposure_s);
    } else {
      t.dark_offset = dm.dark_dn(t.exposure_s);
      t.var_dark_estimate = dm.dark_estimate_variance_dn2(t.exposure_s);
    }
    terms.push_back(t);
  }
  std::stable_sort(terms.begin(), terms.end(),
                   [](const ExposureTerms& a, const ExposureTerms& b) { return a.tm > b.tm; });
  return terms;
}

// The merge runs over blocks of kBlock pixels, exposure by exposure, with every per-pixel
// quantity in an array of the block (structure of arrays) and every rule of hdr.h as a select
// rather than a branch, so that the compiler vectorises the loops over the block's pixels.
// Each pixel goes through the same operations in the same order as a pixel-by-pixel merge
// would (the exposures summed most light first), so the result does not depend on the block
// size, the threads or the vectorisation.
constexpr std::size_t kBlock = 256;

// On x86-64 ELF systems (GNU ifunc), the block loops are compiled twice, for AVX2 (4 doubles a
// vector) and for the baseline (SSE2, 2), and the processor's is chosen when the program
// loads. The two give the same bits: the file is compiled with -ffp-contract=off
// (calibration/CMakeLists.txt), so no multiply and add are fused in either.
#if defined(__x86_64__) && defined(__ELF__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#define GONIO_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#endif
#endif
#ifndef GONIO_VECTOR_CLONES
#define GONIO_VECTOR_CLONES
#endif

// Masks are doubles, 1 or 0, like the values they select between, so that a loop over a
// block compares, combines (products, max) and selects in the same vector lanes. A product of
// a mask and a finite value is exact (the value or zero), so masking changes no value; every
// weight and term is finite, since lit_exposures keeps t · m within 10^±30 s·A.
// max(0, v) and "a or b" of two masks, by value (std::max returns a reference, a select of
// addresses that the vectoriser does not turn into a select of values).
inline double positive(double v) {
  return v > 0.0 ? v : 0.0;
}
inline double either(double a, double b) {
  return a > b ? a : b;
}

struct Block {
  double x[kMaxLitExposures][kBlock];     // (y_k − dark_k)/(t_k m_k)
  double dark[kMaxLitExposures][kBlock];  // dark_k
  // Below saturation by value, with every exposure of less light below it too (saturated in
  // one exposure means saturated in every one with more light).
  double ok[kMaxLitExposures][kBlock];
  double pred[kMaxLitExposures][kBlock];   // ok, and the prediction + margin σ below saturation
  double above[kMaxLitExposures][kBlock];  // the predicted signal reaches the noise floor
  double raw[kBlock];                      // one exposure's raw values
  double est[kBlock];                      // the current estimate r̂
  double sw[kBlock], swx[kBlock], used[kBlock];
  double any_pred_above[kBlock], any_pred[kBlock], any_ok_above[kBlock];
};

// x_k, dark_k and ok_k of the block's n pixels from `begin`, and the first estimate: the most
// light of the ok exposures (the longest unsaturated one), or the least light's x when none.
GONIO_VECTOR_CLONES void block_estimates(const MergeConstants& m, std::size_t begin, std::size_t n,
                                         Block& b) {
  const int K = int(m.terms.size());
  for (int k = 0; k < K; ++k) {
    const ExposureTerms& t = m.terms[std::size_t(k)];
    const std::uint16_t* raw = t.raw + begin;
    double* x = b.x[k];
    double* dark = b.dark[k];
    double* ok = b.ok[k];
    if (t.dark_pixels) {
      const float* dp = t.dark_pixels + begin;
      for (std::size_t j = 0; j < n; ++j)
        dark[j] = double(dp[j]) + t.dark_offset;
    } else {
      for (std::size_t j = 0; j < n; ++j)
        dark[j] = t.dark_offset;
    }
    for (std::size_t j = 0; j < n; ++j)  // through int32: SSE2 converts that to double
      b.raw[j] = double(std::int32_t(raw[j]));
    for (std::size_t j = 0; j < n; ++j) {
      x[j] = (b.raw[j] - dark[j]) * t.inv_tm;
      ok[j] = b.raw[j] < m.sat ? 1.0 : 0.0;
    }
  }
  for (int k = K - 2; k >= 0; --k) {
    for (std::size_t j = 0; j < n; ++j)
      b.ok[k][j] *= b.ok[k + 1][j];
  }
  for (std::size_t j = 0; j < n; ++j)
    b.est[j] = b.x[K - 1][j];
  for (int k = K - 2; k >= 0; --k) {
    for (std::size_t j = 0; j < n; ++j) {
      const double ok = b.ok[k][j], x = b.x[k][j], est = b.est[j];  // loaded unconditionally
      b.est[j] = ok != 0.0 ? x : est;
    }
  }
}

// One round at the estimate: which exposures each pixel uses (hdr.h: below saturation by
// value and by the prediction, above the noise floor if any is), then their weighted mean
// r̂ = Σ x_k w_k / Σ w_k with w_k = 1/σ²_k = (t_k m_k)² / var_k, into est, sw and swx.
GONIO_VECTOR_CLONES void block_round(const MergeConstants& m, std::size_t n, Block& b) {
  const int K = int(m.terms.size());
  for (std::size_t j = 0; j < n; ++j) {
    b.any_pred_above[j] = 0;
    b.any_pred[j] = 0;
    b.any_ok_above[j] = 0;
  }
  for (int k = 0; k < K; ++k) {
    const ExposureTerms& t = m.terms[std::size_t(k)];
    for (std::size_t j = 0; j < n; ++j) {
      const double est = b.est[j], ok = b.ok[k][j];
      const double sig = positive(est) * t.tm;
      const double var_dn = sig * m.inv_k + t.var_dark_temporal;
      // dark + sig + margin σ < sat, without the square root.
      const double headroom = m.sat - b.dark[k][j] - sig;
      const bool fits = (headroom > 0.0) & (headroom * headroom > m.margin2 * var_dn);
      const double room = fits ? 1.0 : 0.0;
      const double pred = ok * room;
      const double above = sig >= t.floor_dn ? 1.0 : 0.0;
      b.pred[k][j] = pred;
      b.above[k][j] = above;
      b.any_pred_above[j] = either(b.any_pred_above[j], pred * above);
      b.any_pred[j] = either(b.any_pred[j], pred);
      b.any_ok_above[j] = either(b.any_ok_above[j], ok * above);
    }
  }
  for (std::size_t j = 0; j < n; ++j) {
    b.sw[j] = 0;
    b.swx[j] = 0;
    b.used[j] = 0;
  }
  for (int k = 0; k < K; ++k) {
    const ExposureTerms& t = m.terms[std::size_t(k)];
    const double tm2 = t.tm * t.tm;
    for (std::size_t j = 0; j < n; ++j) {
      const double pred = b.pred[k][j], above = b.above[k][j], ok = b.ok[k][j];
      const double pa = b.any_pred_above[j], p = b.any_pred[j];
      // pred·above if any exposure is both, else pred if any is, else ok; all 0 or 1.
      const double use = pa * (pred * above) + (1.0 - pa) * (p * pred + (1.0 - p) * ok);
      const double var_dn =
          positive(b.est[j]) * t.tm * m.inv_k + t.var_dark_temporal + t.var_dark_estimate;
      const double w = tm2 / var_dn;
      b.sw[j] += w * use;
      b.swx[j] += (w * b.x[k][j]) * use;
      b.used[j] += use;
    }
  }
  // A pixel that uses nothing (no ok exposure; its output is the lower bound) keeps its
  // estimate, rather than 0/0.
  for (std::size_t j = 0; j < n; ++j) {
    const double sw = b.sw[j], swx = b.swx[j], est = b.est[j];
    b.est[j] = b.used[j] != 0.0 ? swx / sw : est;
  }
}

// The block's pixels into `out`: the weighted mean, or, saturated in every exposure (no ok
// exposure) or within the margin of saturation even in the least light (no exposure passes
// the prediction), the least light's value as a lower bound, flagged saturated.
void block_output(const MergeConstants& m, std::size_t begin, std::size_t n, const Block& b,
                  LinearImage& out) {
  const int K = int(m.terms.size());
  const ExposureTerms& least = m.terms[std::size_t(K - 1)];
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = begin + j;
    if (b.ok[K - 1][j] == 0.0 || b.any_pred[j] == 0.0) {
      const double x = b.x[K - 1][j];
      const double var_dn =
          std::max(0.0, x * least.tm) * m.inv_k + least.var_dark_temporal + least.var_dark_estimate;
      out.rate[i] = float(x);
      out.variance[i] = float(var_dn * least.inv_tm * least.inv_tm);
      out.used[i] = 0;
      out.flags[i] = kPixelSaturated;
      continue;
    }
    out.rate[i] = float(b.est[j]);
    out.variance[i] = float(1 / b.sw[j]);
    out.used[i] = std::uint8_t(b.used[j]);
    if (b.any_ok_above[j] == 0.0) out.flags[i] = kPixelNoSignal;
  }
}

// Pixels [begin, end): the first estimate from the longest unsaturated exposure, then
// `iterations` rounds of choosing the exposures and their weighted mean at the estimate. A
// pixel without an ok exposure takes the rounds too (with nothing used) and is then replaced
// by its lower bound, so every pixel of a block runs the same code.
void merge_range(const MergeConstants& m, std::size_t begin, std::size_t end, Block& b,
                 LinearImage& out) {
  for (std::size_t b0 = begin; b0 < end; b0 += kBlock) {
    const std::size_t n = std::min(kBlock, end - b0);
    block_estimates(m, b0, n, b);
    for (int it = 0; it < m.iterations; ++it)
      block_round(m, n, b);
    block_output(m, b0, n, b, out);
  }
}

// Every pixel of the ROI, on `threads` threads of whole rows each; each pixel is computed the
// same way whichever thread runs it.
void merge_pixels(const MergeConstants& m, const Roi& roi, int threads, LinearImage& out) {
  const std::size_t npx = std::size_t(roi.width) * std::size_t(roi.height);
  // Each thread's block, allocated here (an allocation failure is an exception of the
  // caller's, not a terminate in a thread) and not zeroed: every value is written before
  // it is read.
  std::vector<std::unique_ptr<Block>> blocks;
  for (int t = 0; t < threads; ++t)
    blocks.push_back(std::make_unique_for_overwrite<Block>());
  if (threads == 1) {
    merge_range(m, 0, npx, *blocks[0], out);
    return;
  }
  const auto run = [&](std::size_t begin, std::size_t end, Block* block) {
    merge_range(m, begin, end, *block, out);
  };
  std::vector<std::jthread> pool;
  pool.reserve(std::size_t(threads));
  for (int t = 0; t < threads; ++t) {
    const std::size_t r0 = std::size_t(roi.height) * std::size_t(t) / std::size_t(threads);
    const std::size_t r1 = std::size_t(roi.height) * std::size_t(t + 1) / std::size_t(threads);
    pool.emplace_back(run, r0 * std::size_t(roi.width), r1 * std::size_t(roi.width),
                      blocks[std::size_t(t)].get());
  }
}

}  // namespace

Result<void> MergeOptions::validate() const {
  if (!std::isfinite(saturation_margin_sigma) || saturation_margin_sigma < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "merge options: saturation_margin_sigma = {}; must be >= 0",
                      saturation_margin_sigma);
  }
  if (!std::isfinite(noise_floor_sigma) || noise_floor_sigma < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "merge options: noise_floor_sigma = {}; must be >= 0", noise_floor_sigma);
  }
  if (iterations < 1 || iterations > 10) {
    return make_error(ErrorCode::kInvalidArgument,
                      "merge options: iterations = {}; must be in 1 … 10", iterations);
  }
  if (threads < 1 || threads > 256) {
    return make_error(ErrorCode::kInvalidArgument,
                      "merge options: threads = {}; must be in 1 … 256", threads);
  }
  return {};
}

Result<LinearImage> merge_hdr(std::span<const Exposure> exposures, const SensorCalibration& cal,
                              const MergeOptions& options) {
  GONIO_TRY(options.validate());
  if (exposures.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "HDR merge: no exposures");
  }
  GONIO_TRY(check_calibration(cal));
  auto lit = lit_exposures(exposures, cal);
  if (!lit) return make_error(std::move(lit).error());
  const Roi roi = exposures[0].frame.meta.roi;
  std::vector<float> offset_map_part;
  auto offset_map = offset_map_over(cal.dark, roi, offset_map_part);
  if (!offset_map) return make_error(std::move(offset_map).error());

  std::vector<std::vector<float>> dark_means;  // owned per-pixel darks (dark frames)
  MergeConstants m;
  m.terms = exposure_terms(exposures, *lit, cal.dark, *offset_map, options, dark_means);
  m.sat = cal.saturation_dn.value;
  m.inv_k = 1 / cal.conversion_gain_e_per_dn.value;
  m.margin2 = options.saturation_margin_sigma * options.saturation_margin_sigma;
  m.iterations = options.iterations;

  const std::size_t npx = std::size_t(roi.width) * std::size_t(roi.height);
  LinearImage out;
  out.roi = roi;
  out.rate.assign(npx, 0.0f);
  out.variance.assign(npx, 0.0f);
  out.flags.assign(npx, 0);
  out.used.assign(npx, 0);
  merge_pixels(m, roi, std::min<int>(options.threads, std::max(1, roi.height)), out);
  return out;
}

}  // namespace gonio::calibration
