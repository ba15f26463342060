// NoiseKeys: what gonio-sim's noise is keyed on, so that every frame the camera delivers,
// and every monitor reading taken with it, is a pure function of the seed, where the gantry
// was sent, the exposure time and the frame's index since the last move command; not of
// wall time, simulated time, or how many frames came before the move (docs/simulator.md,
// "Determinism"). A target redone after a crash of the client then gives the same frames
// and the same readings as in an uninterrupted run.
//
// The gantry is read through a callback: the commanded target of each axis (counts, in the
// host's frame: TARGET_POS, `move abs`; 0 while homing), the number of move and home
// commands the axes have accepted (AxisSnapshot::commands), and what the holder carries (the
// sample, or a calibration object in its place). Whenever any of these changes (a move to
// the same place is a move, homing is one, so is mounting another object), both indices
// below restart at 0. With H(a, b, c) = counter_rng::stream_key(a, b, c) (nested SplitMix64
// finalisers) and b(x) the bit pattern of a double:
//   pose key     P   = H(H(b(t_light), b(t_detector), b(t_tilt)), b(t_azimuth), mounted)
//                      (an axis the instrument does not have counts as target 0; mounted
//                      is 0 for the sample, so the white standard seen at a pose where the
//                      sample was has its own noise)
//   frame key    F_n = H(P, b(exposure_us), n),   n = frames since the last move command
//   reading key  R   = H(C, kMonitorDomain, m),   C = F of the last frame since the move,
//                      or H(P, kBeforeFirstFrame, 0) before the first; m = readings since
//                      that frame (or since the move)
// The consumers mix their own seed in: the sensor draws from (seed, F_n, pixel), the
// monitor photodiode from (seed, R). So a client that repeats the same commands in the same
// order (move, then exposures and monitor readings) gets the same values, however long it
// waits in between.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <mutex>

namespace gonio::sim {

// What the keys read from the gantry.
struct GantryCommand {
  std::array<double, 4> targets{};  // light, detector, tilt, azimuth: counts, host frame
  std::uint64_t commands = 0;       // accepted move and home commands, summed over the axes
  std::uint64_t mounted = 0;        // what the holder carries: 0 the sample, others a tag
};

struct FrameKey {
  std::uint64_t pose = 0;   // P
  std::uint64_t index = 0;  // n, frames since the last move command
  std::uint64_t value = 0;  // F_n: the sensor's frame number for its counter-based noise
                            // (never ~0, which the sensor's fixed pattern uses)
};

class NoiseKeys {
 public:
  using GantryReader = std::function<GantryCommand()>;

  // `gantry` is called on every key, from the threads that ask for keys; it must be
  // thread-safe and must not call back into this object.
  explicit NoiseKeys(GantryReader gantry);

  // The key of the next frame at this exposure (µs, as applied), counting it.
  FrameKey next_frame(double exposure_us);
  // The key of the next monitor reading, counting it.
  std::uint64_t next_monitor_reading();

  // P for these targets and this object on the holder.
  static std::uint64_t pose_key(const std::array<double, 4>& targets, std::uint64_t mounted = 0);

  // For `camera status`: P and n as they stand (without counting anything).
  FrameKey peek();

 private:
  void sync_locked();

  GantryReader gantry_;
  std::mutex mutex_;
  bool synced_ = false;
  GantryCommand last_;
  std::uint64_t pose_ = 0;
  std::uint64_t frames_ = 0;    // n of the next frame
  std::uint64_t context_ = 0;   // C
  std::uint64_t readings_ = 0;  // m of the next reading
};

}  // namespace gonio::sim
