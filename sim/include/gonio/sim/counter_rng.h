// Counter-based random numbers for the simulator: every draw is a hash of its coordinates
// (a seed, two 64-bit counters, the draw's index), never the state of a sequential
// generator, so a value depends only on what it is keyed on: not on the number of threads,
// the order of evaluation, or how many values were drawn before it. The sensor keys its
// draws on (seed, frame key, sensor pixel), the monitor photodiode on (seed, reading key);
// noise_keys.h says what the frame and reading keys are.
//
// The hash is SplitMix64's output function (S. Vigna, xoshiro/splitmix64.c), a bijective
// mixer whose output bits each depend on every input bit. Poisson variates: inversion for
// μ < 10, Hörmann's PTRS transformed rejection above (W. Hörmann, "The transformed rejection
// method for generating Poisson random variables", Insurance: Mathematics and Economics 12,
// 1993); normals by Box–Muller.
#pragma once

#include <cstdint>

namespace gonio::sim::counter_rng {

// SplitMix64's output function applied to z + the golden-ratio increment.
std::uint64_t mix(std::uint64_t z);
// The key of one (seed, a, b) stream: nested finalisers, mix(mix(mix(seed) ^ a) ^ b).
std::uint64_t stream_key(std::uint64_t seed, std::uint64_t a, std::uint64_t b);
// The draw-th 64-bit output of that stream: SplitMix64 seeded with the key, so each draw
// costs one finaliser.
std::uint64_t hash(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t draw);

// A stream of uniforms in (0, 1) and derived variates for one (seed, a, b).
class Stream {
 public:
  Stream(std::uint64_t seed, std::uint64_t a, std::uint64_t b) : key_(stream_key(seed, a, b)) {}
  double uniform();
  double normal();
  std::int64_t poisson(double mean);

 private:
  std::uint64_t key_;
  std::uint64_t draw_ = 0;
};

}  // namespace gonio::sim::counter_rng
