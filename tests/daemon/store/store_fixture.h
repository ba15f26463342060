// Shared by the store tests: a run of synthetic targets whose frames and samples are a
// pure function of the target index, so that a run written in pieces (with crashes in
// between) can be compared with one written at once.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gonio/store/store.h"

namespace gonio::store::testing {

inline constexpr int kExposures = 2;
inline constexpr int kSamplesPerTarget = 12;
// The camera's image of a target and the sample's region in it, sensor pixels.
inline constexpr Roi kImageRoi{100, 50, 96, 64};
inline constexpr Roi kCrop{120, 60, 48, 40};

inline RunSpec make_run_spec(int targets) {
  RunSpec spec;
  spec.plan = "# a test plan\nsweep theta_i 0..60\n";
  spec.provenance.sample_id = "S-042";
  spec.provenance.sample_description = "brushed aluminium, 50 mm";
  spec.provenance.operator_name = "A. Tester";
  spec.provenance.x_axis_orientation = "brushing direction along the notched edge";
  spec.provenance.white_standard = "R(0°/45°) = 0.952 ± 0.0024 (k = 1), serial SRS-95-0417";
  spec.provenance.devices = {{"camera", "gonio", "sim-camera", "0001", "1.2"},
                             {"axis light", "gonio", "sim-axis", "L1", "7"}};
  for (int k = 0; k < targets; ++k)
    spec.targets.push_back(TargetSpec{0.5 * k, 0, 10 + 0.25 * k, 180, {1.0 * k, -2.0 * k, 3, 4}});
  return spec;
}

// Pixels of one exposure of one target: a deterministic pattern using all 16 bits.
inline std::vector<std::uint16_t> make_pixels(int target, int exposure) {
  std::vector<std::uint16_t> p(static_cast<std::size_t>(kImageRoi.width * kImageRoi.height));
  std::uint32_t x = 2654435761u * static_cast<std::uint32_t>(target * 7 + exposure + 1);
  for (auto& v : p) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    v = static_cast<std::uint16_t>(x);
  }
  return p;
}

inline brdf::MeasuredSample make_sample(int target, int k) {
  brdf::MeasuredSample s;
  s.theta_i_deg = 0.5 * target;
  s.phi_i_deg = 0;
  s.theta_o_deg = 10 + 0.25 * target + 0.01 * k;
  s.phi_o_deg = 180 - 0.1 * k;
  s.brdf = 0.1 + 0.001 * target + 1e-5 * k;
  s.sigma = 0.002;
  s.sigma_sys = 0.003;
  s.pixels = 256 - k;
  s.flags = static_cast<std::uint16_t>(k == 3 ? 0x1 : (k == 5 ? 0x40 : 0));  // one saturated
  s.x_mm = -10 + k;
  s.y_mm = 5 - 0.5 * k;
  s.u_px = 600 + target;
  s.v_px = 500 + k;
  return s;
}

// A commit with its pixel buffers (FrameInput only points at them).
struct OwnedCommit {
  std::vector<std::vector<std::uint16_t>> pixels;
  TargetCommit commit;
};

inline OwnedCommit make_commit(int target) {
  OwnedCommit c;
  c.commit.target = target;
  c.commit.started_utc = "2024-05-01T12:00:00.000Z";
  for (int e = 0; e < kExposures; ++e)
    c.pixels.push_back(make_pixels(target, e));
  for (int e = 0; e < kExposures; ++e) {
    FrameInput f;
    f.exposure_index = e;
    f.exposure_us = 1000.0 * (1 << (3 * e));
    f.gain_db = 0;
    f.black_level = 64;
    f.monitor_a = 1.5e-6;
    f.utc = "2024-05-01T12:00:01.000Z";
    f.image_roi = kImageRoi;
    f.pixels = c.pixels[static_cast<std::size_t>(e)];
    f.crop = kCrop;
    c.commit.frames.push_back(f);
  }
  for (int k = 0; k < kSamplesPerTarget; ++k)
    c.commit.samples.push_back(make_sample(target, k));
  return c;
}

// Options with the reserve off (tests that want it set it).
inline StoreOptions test_options() {
  StoreOptions o;
  o.reserve_bytes = 0;
  return o;
}

}  // namespace gonio::store::testing
