// The keys of the simulator's noise: see noise_keys.h for what they are made of and why.
#include "gonio/sim/noise_keys.h"

#include <bit>

#include "gonio/sim/counter_rng.h"

namespace gonio::sim {
namespace {

// Second coordinates no frame key uses: the bit patterns of negative NaNs, which no
// exposure time (positive, finite) has.
constexpr std::uint64_t kBeforeFirstFrame = 0xfff0'0000'0000'0b4fULL;
constexpr std::uint64_t kMonitorDomain = 0xfff0'0000'0000'3a0eULL;
// The sensor's frame number of its fixed pattern (sensor_model.cc): never a frame key.
constexpr std::uint64_t kReservedFrame = ~std::uint64_t{0};

std::uint64_t bits(double x) {
  return std::bit_cast<std::uint64_t>(x + 0.0);  // −0 and +0 alike
}

}  // namespace

NoiseKeys::NoiseKeys(GantryReader gantry) : gantry_(std::move(gantry)) {}

std::uint64_t NoiseKeys::pose_key(const std::array<double, 4>& targets, std::uint64_t mounted) {
  using counter_rng::stream_key;
  return stream_key(stream_key(bits(targets[0]), bits(targets[1]), bits(targets[2])),
                    bits(targets[3]), mounted);
}

void NoiseKeys::sync_locked() {
  const GantryCommand now = gantry_ ? gantry_() : GantryCommand{};
  if (synced_ && now.commands == last_.commands && now.targets == last_.targets &&
      now.mounted == last_.mounted)
    return;
  synced_ = true;
  last_ = now;
  pose_ = pose_key(now.targets, now.mounted);
  frames_ = 0;
  readings_ = 0;
  context_ = counter_rng::stream_key(pose_, kBeforeFirstFrame, 0);
}

FrameKey NoiseKeys::next_frame(double exposure_us) {
  std::lock_guard lock(mutex_);
  sync_locked();
  FrameKey key;
  key.pose = pose_;
  key.index = frames_++;
  key.value = counter_rng::stream_key(pose_, bits(exposure_us), key.index);
  if (key.value == kReservedFrame) key.value = 0;  // one key in 2^64
  context_ = key.value;
  readings_ = 0;
  return key;
}

std::uint64_t NoiseKeys::next_monitor_reading() {
  std::lock_guard lock(mutex_);
  sync_locked();
  return counter_rng::stream_key(context_, kMonitorDomain, readings_++);
}

FrameKey NoiseKeys::peek() {
  std::lock_guard lock(mutex_);
  sync_locked();
  return FrameKey{pose_, frames_, 0};
}

}  // namespace gonio::sim
