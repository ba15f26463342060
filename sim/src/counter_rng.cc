// Counter-based random numbers: see counter_rng.h for the construction and its sources.
#include "gonio/sim/counter_rng.h"

#include <array>
#include <cmath>
#include <numbers>

namespace gonio::sim::counter_rng {
namespace {

constexpr std::uint64_t kGolden = 0x9e3779b97f4a7c15ULL;

// log k! : a table below 16, Stirling's series above (error < 1e-12 there).
double log_factorial(std::int64_t k) {
  static const std::array<double, 16> table = [] {
    std::array<double, 16> t{};
    double acc = 0;
    for (int i = 1; i < 16; ++i) {
      acc += std::log(double(i));
      t[i] = acc;
    }
    return t;
  }();
  if (k < 16) return table[std::size_t(k)];
  const double n = double(k) + 1;  // log Γ(n)
  const double inv = 1.0 / n;
  const double inv2 = inv * inv;
  return (n - 0.5) * std::log(n) - n + 0.5 * std::log(2 * std::numbers::pi) +
         inv * (1.0 / 12 - inv2 * (1.0 / 360 - inv2 * (1.0 / 1260 - inv2 / 1680)));
}

}  // namespace

std::uint64_t mix(std::uint64_t z) {
  z += kGolden;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t stream_key(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return mix(mix(mix(seed) ^ a) ^ b);
}

std::uint64_t hash(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t draw) {
  // SplitMix64 itself from the stream's key: the draw-th output of the generator seeded
  // with it (mix() adds the golden-ratio increment).
  return mix(stream_key(seed, a, b) + draw * kGolden);
}

double Stream::uniform() {
  // 53 random bits, offset by half a step: strictly inside (0, 1).
  const std::uint64_t h = mix(key_ + draw_++ * kGolden);
  return (double(h >> 11) + 0.5) * 0x1.0p-53;
}

double Stream::normal() {
  const double u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

std::int64_t Stream::poisson(double mean) {
  if (!(mean > 0)) return 0;
  if (mean < 10) {
    // Inversion: walk up the cumulative distribution.
    const double u = uniform();
    double p = std::exp(-mean);
    double cdf = p;
    std::int64_t k = 0;
    while (u > cdf && k < 200) {
      ++k;
      p *= mean / double(k);
      cdf += p;
    }
    return k;
  }
  // PTRS (Hörmann 1993, the constants of his table 1 and algorithm).
  const double slam = std::sqrt(mean);
  const double loglam = std::log(mean);
  const double b = 0.931 + 2.53 * slam;
  const double a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
  const double v_r = 0.9277 - 3.6224 / (b - 2);
  for (;;) {
    const double u = uniform() - 0.5;
    const double v = uniform();
    const double us = 0.5 - std::abs(u);
    const double kf = std::floor((2 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= v_r) return std::int64_t(kf);
    if (kf < 0 || (us < 0.013 && v > us)) continue;
    const auto k = std::int64_t(kf);
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <=
        -mean + kf * loglam - log_factorial(k)) {
      return k;
    }
  }
}

}  // namespace gonio::sim::counter_rng
