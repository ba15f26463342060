// The HDR merge (vectorised over blocks of pixels, hdr.cc) against the pixel-by-pixel merge it
// replaced, kept here as the reference: on brackets of the simulated sensor of one, two and
// five exposures over five decades, saturated and below the noise floor, with the lamp
// drifting between exposures, with and without an offset map over the frames' ROI, and with
// the options that change a choice (rounds, saturation margin, noise floor) and threads, the
// rates, variances, flags and exposure counts are the same, bit for bit. Both run the same
// operations in the same order on each pixel, so any difference is a change of behaviour.
// (Dark frames and an offset map over a larger region reach the same per-pixel dark values;
// hdr_test covers them. On a processor with AVX2 this compares the AVX2 build of the blocks.)
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <vector>

#include "gonio/calibration/hdr.h"
#include "sensor_series.h"

namespace gonio::calibration {
namespace {

using testing::measured_calibration;
using testing::RigShot;
using testing::sensor_rig;
using testing::small_roi;
using testing::uniform_rates;

// ---- The reference: the merge as it was, one pixel at a time (dark model or offset map).

struct RefTerms {
  const std::uint16_t* raw = nullptr;
  const float* dark_pixels = nullptr;
  double dark_offset = 0, tm = 0, inv_tm = 0, var_dark_temporal = 0, var_dark_estimate = 0,
         floor_dn = 0;
};

struct RefMerge {
  std::vector<RefTerms> terms;  // most light first
  double sat = 0, inv_k = 0, margin2 = 0;
  int iterations = 0;

  RefMerge(std::span<const Exposure> exposures, const SensorCalibration& cal,
           const MergeOptions& o) {
    const DarkModel& dm = cal.dark;
    for (const Exposure& e : exposures) {
      RefTerms t;
      t.raw = e.frame.pixels.data();
      const double s = e.exposure_s();
      t.tm = s * e.monitor_a;
      t.inv_tm = 1 / t.tm;
      t.var_dark_temporal = dm.temporal_variance_dn2(s);
      t.floor_dn = o.noise_floor_sigma * std::sqrt(t.var_dark_temporal);
      if (!dm.offset_map.empty()) {
        t.dark_pixels = dm.offset_map.data();
        t.dark_offset = dm.rate_dn_per_s.value * s;
      } else {
        t.dark_offset = dm.dark_dn(s);
      }
      t.var_dark_estimate = dm.dark_estimate_variance_dn2(s);
      terms.push_back(t);
    }
    std::stable_sort(terms.begin(), terms.end(),
                     [](const RefTerms& a, const RefTerms& b) { return a.tm > b.tm; });
    sat = cal.saturation_dn.value;
    inv_k = 1 / cal.conversion_gain_e_per_dn.value;
    margin2 = o.saturation_margin_sigma * o.saturation_margin_sigma;
    iterations = o.iterations;
  }

  void saturated(const double* x, std::size_t i, LinearImage& out) const {
    const RefTerms& t = terms.back();
    const double x0 = x[terms.size() - 1];
    const double var_dn =
        std::max(0.0, x0 * t.tm) * inv_k + t.var_dark_temporal + t.var_dark_estimate;
    out.rate[i] = float(x0);
    out.variance[i] = float(var_dn * t.inv_tm * t.inv_tm);
    out.used[i] = 0;
    out.flags[i] = kPixelSaturated;
  }

  void pixel(std::size_t i, LinearImage& out) const {
    const int K = int(terms.size());
    double x[32], dark[32];
    std::uint32_t ok_raw = 0;
    for (int k = 0; k < K; ++k) {
      const RefTerms& t = terms[std::size_t(k)];
      const double raw = t.raw[i];
      dark[k] = t.dark_pixels ? double(t.dark_pixels[i]) + t.dark_offset : t.dark_offset;
      x[k] = (raw - dark[k]) * t.inv_tm;
      ok_raw = raw < sat ? ok_raw | (1u << k) : 0;
    }
    if (ok_raw == 0) return saturated(x, i, out);
    double est = x[std::countr_zero(ok_raw)], variance = 0;
    std::uint32_t use = 0;
    bool no_signal = false, near_saturation = false;
    for (int it = 0; it < iterations; ++it) {
      std::uint32_t ok_pred = 0, above_floor = 0;
      for (int k = 0; k < K; ++k) {
        if (!(ok_raw >> k & 1u)) continue;
        const RefTerms& t = terms[std::size_t(k)];
        const double sig = std::max(0.0, est) * t.tm;
        const double var_dn = sig * inv_k + t.var_dark_temporal;
        const double headroom = sat - dark[k] - sig;
        if (headroom > 0 && headroom * headroom > margin2 * var_dn) ok_pred |= 1u << k;
        if (sig >= t.floor_dn) above_floor |= 1u << k;
      }
      use = ok_pred & above_floor;
      no_signal = (ok_raw & above_floor) == 0;
      near_saturation = false;
      if (use == 0) use = ok_pred;
      if (use == 0) {
        near_saturation = true;
        use = ok_raw;
      }
      double sw = 0, swx = 0;
      for (int k = 0; k < K; ++k) {
        if (!(use >> k & 1u)) continue;
        const RefTerms& t = terms[std::size_t(k)];
        const double var_dn =
            std::max(0.0, est) * t.tm * inv_k + t.var_dark_temporal + t.var_dark_estimate;
        const double w = t.tm * t.tm / var_dn;
        sw += w;
        swx += w * x[k];
      }
      est = swx / sw;
      variance = 1 / sw;
    }
    if (near_saturation) return saturated(x, i, out);
    out.rate[i] = float(est);
    out.variance[i] = float(variance);
    out.used[i] = std::uint8_t(std::popcount(use));
    if (no_signal) out.flags[i] = kPixelNoSignal;
  }

  LinearImage run(const Roi& roi) const {
    const std::size_t n = std::size_t(roi.width) * std::size_t(roi.height);
    LinearImage out;
    out.roi = roi;
    out.rate.assign(n, 0.0f);
    out.variance.assign(n, 0.0f);
    out.flags.assign(n, 0);
    out.used.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i)
      pixel(i, out);
    return out;
  }
};

// ---- The cases.

// Φ over `decades` below `peak`, log-spaced along the pixels, with every 7th pixel dark
// (below the noise floor at every exposure).
sim::RateImage scene(const sim::BinnedRoi& roi, double peak, double decades) {
  sim::RateImage r = uniform_rates(roi, 0);
  const std::size_t n = r.electrons_per_s.size();
  for (std::size_t i = 0; i < n; ++i)
    r.electrons_per_s[i] =
        i % 7 == 3 ? 0.0 : peak * std::pow(10.0, -decades * double(i) / double(n - 1));
  return r;
}

std::vector<Exposure> bracket(const sim::RateImage& rates, const std::vector<double>& times_s,
                              std::uint64_t first_frame, bool drift) {
  std::vector<Exposure> out;
  for (std::size_t k = 0; k < times_s.size(); ++k) {
    RigShot shot;
    shot.exposure_us = times_s[k] * 1e6;
    shot.frame_number = first_frame + k;
    shot.lamp.relative_output = drift ? 1.0 + 0.03 * std::sin(1.3 * double(k)) : 1.0;
    sim::RateImage lit = rates;
    for (double& e : lit.electrons_per_s)
      e *= shot.lamp.relative_output;
    out.push_back(sensor_rig().to_exposure(lit, shot));
  }
  return out;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

void expect_same(const std::vector<Exposure>& frames, const SensorCalibration& cal,
                 const MergeOptions& o, const char* what) {
  auto merged = merge_hdr(frames, cal, o);
  ASSERT_TRUE(merged) << merged.error().message;
  const LinearImage ref = RefMerge(frames, cal, o).run(frames[0].frame.meta.roi);
  std::size_t saturated = 0, no_signal = 0, differ = 0;
  for (std::size_t i = 0; i < ref.rate.size(); ++i) {
    saturated += ref.flags[i] == kPixelSaturated;
    no_signal += ref.flags[i] == kPixelNoSignal;
    differ += ref.flags[i] != merged->flags[i] || ref.used[i] != merged->used[i];
  }
  std::printf("%s: %zu pixels, %zu saturated, %zu below the floor, %zu differ\n", what,
              ref.rate.size(), saturated, no_signal, differ);
  EXPECT_TRUE(same_bits(merged->rate, ref.rate)) << what;
  EXPECT_TRUE(same_bits(merged->variance, ref.variance)) << what;
  EXPECT_EQ(merged->flags, ref.flags) << what;
  EXPECT_EQ(merged->used, ref.used) << what;
}

// 300 × 61 pixels: not a multiple of the merge's block, so the last block is partial.
const sim::BinnedRoi kRoi = small_roi(300, 61);

TEST(HdrMergeReference, BitForBitOnBracketsOfTheSimulatedSensor) {
  const sim::RateImage rates = scene(kRoi, 5e7, 5);
  const std::vector<double> five = {1e-4, 1e-3, 1e-2, 1e-1, 1.0};
  const std::vector<double> two = {2e-3, 1.5e-2};  // a planner's short bracket, many saturated
  const std::vector<double> one = {5e-3};
  std::uint64_t frame = 40000;
  for (const bool drift : {false, true}) {
    for (const auto* times : {&five, &two, &one}) {
      const auto frames = bracket(rates, *times, frame, drift);
      frame += 100;
      expect_same(frames, measured_calibration(), {},
                  drift ? "drifting lamp, defaults" : "steady lamp, defaults");
      MergeOptions o;
      o.iterations = 1;
      o.saturation_margin_sigma = 0;
      o.noise_floor_sigma = 10;
      expect_same(frames, measured_calibration(), o, "one round, no margin, floor 10 σ");
      o.iterations = 5;
      o.saturation_margin_sigma = 6;
      o.noise_floor_sigma = 0;
      o.threads = 3;
      expect_same(frames, measured_calibration(), o, "five rounds, margin 6 σ, 3 threads");
    }
  }
}

TEST(HdrMergeReference, BitForBitWithAnOffsetMap) {
  SensorCalibration cal = measured_calibration();
  DarkModel& d = cal.dark;
  d.roi = {kRoi.offset_x, kRoi.offset_y, kRoi.width, kRoi.height};
  d.offset_map.resize(std::size_t(kRoi.width) * std::size_t(kRoi.height));
  for (std::size_t i = 0; i < d.offset_map.size(); ++i)  // a fixed pattern of a few DN
    d.offset_map[i] = float(d.offset_dn.value + 3.0 * std::sin(0.37 * double(i)));
  const auto frames = bracket(scene(kRoi, 5e7, 5), {1e-4, 1e-3, 1e-2, 1e-1, 1.0}, 41000, true);
  expect_same(frames, cal, {}, "offset map");
}

}  // namespace
}  // namespace gonio::calibration
