// NoiseKeys without any device: a gantry made of plain numbers, so that each rule of the
// keys (noise_keys.h) is checked on its own.
#include "gonio/sim/noise_keys.h"

#include <gtest/gtest.h>

#include <bit>
#include <set>

#include "gonio/sim/counter_rng.h"

namespace gonio::sim {
namespace {

class FakeGantry {
 public:
  NoiseKeys::GantryReader reader() {
    return [this] { return state_; };
  }
  void move(std::array<double, 4> targets) {
    state_.targets = targets;
    ++state_.commands;
  }
  GantryCommand state_{{40000, -20000, 10000, 0}, 7};
};

TEST(NoiseKeys, FramesCountFromTheLastMoveCommand) {
  FakeGantry gantry;
  NoiseKeys keys(gantry.reader());
  const FrameKey a0 = keys.next_frame(10000);
  const FrameKey a1 = keys.next_frame(10000);
  const FrameKey a2 = keys.next_frame(10000);
  EXPECT_EQ(a0.index, 0u);
  EXPECT_EQ(a1.index, 1u);
  EXPECT_EQ(a2.index, 2u);
  EXPECT_EQ(a0.pose, a1.pose);
  EXPECT_NE(a0.value, a1.value);
  EXPECT_NE(a1.value, a2.value);
  EXPECT_EQ(a0.pose, NoiseKeys::pose_key({40000, -20000, 10000, 0}));
  // F_n = H(P, bits(exposure), n), as documented.
  EXPECT_EQ(a1.value, counter_rng::stream_key(a0.pose, std::bit_cast<std::uint64_t>(10000.0), 1));

  // Away and back, with a different number of frames away: the same keys again.
  gantry.move({0, -20000, 0, 90000});
  for (int i = 0; i < 5; ++i)
    (void)keys.next_frame(2000);
  gantry.move({40000, -20000, 10000, 0});
  const FrameKey b0 = keys.next_frame(10000);
  const FrameKey b1 = keys.next_frame(10000);
  EXPECT_EQ(b0.index, 0u);
  EXPECT_EQ(b0.value, a0.value);
  EXPECT_EQ(b1.value, a1.value);

  // A move to where the gantry already is counts as a move: the index restarts.
  gantry.move({40000, -20000, 10000, 0});
  EXPECT_EQ(keys.next_frame(10000).value, a0.value);
  // So does a changed target without a counted command (a fault reset re-targets in place).
  gantry.state_.targets[2] = 10000.5;
  const FrameKey c0 = keys.next_frame(10000);
  EXPECT_EQ(c0.index, 0u);
  EXPECT_NE(c0.pose, a0.pose);
}

TEST(NoiseKeys, EveryCoordinateChangesTheKey) {
  FakeGantry gantry;
  NoiseKeys keys(gantry.reader());
  std::set<std::uint64_t> seen;
  seen.insert(keys.next_frame(10000).value);
  gantry.move(gantry.state_.targets);
  seen.insert(keys.next_frame(10002).value);  // exposure, one 2 µs step apart
  for (int axis = 0; axis < 4; ++axis) {
    std::array<double, 4> t = {40000, -20000, 10000, 0};
    t[axis] += 1;  // one count on one axis
    gantry.move(t);
    seen.insert(keys.next_frame(10000).value);
  }
  EXPECT_EQ(seen.size(), 6u);
  // Another object on the holder at the same pose: another key, and the index restarts.
  gantry.state_.mounted = 1;
  const FrameKey white = keys.next_frame(10000);
  EXPECT_EQ(white.index, 0u);
  EXPECT_EQ(white.pose, NoiseKeys::pose_key(gantry.state_.targets, 1));
  seen.insert(white.value);
  EXPECT_EQ(seen.size(), 7u);
  // Targets are compared by value: −0 is 0.
  EXPECT_EQ(NoiseKeys::pose_key({0, 0, 0, -0.0}), NoiseKeys::pose_key({0, 0, 0, 0}));
  // The order of the axes matters.
  EXPECT_NE(NoiseKeys::pose_key({1, 2, 3, 4}), NoiseKeys::pose_key({2, 1, 3, 4}));
}

TEST(NoiseKeys, MonitorReadingsCountFromTheLastFrameOrMove) {
  FakeGantry gantry;
  NoiseKeys keys(gantry.reader());
  const std::uint64_t r0 = keys.next_monitor_reading();
  const std::uint64_t r1 = keys.next_monitor_reading();
  (void)keys.next_frame(10000);
  const std::uint64_t after0 = keys.next_monitor_reading();
  const std::uint64_t after1 = keys.next_monitor_reading();
  std::set<std::uint64_t> all = {r0, r1, after0, after1};
  EXPECT_EQ(all.size(), 4u);

  // Back at the same pose after other readings and frames elsewhere: the same readings.
  gantry.move({1, 2, 3, 4});
  (void)keys.next_monitor_reading();
  (void)keys.next_frame(10000);
  gantry.move({40000, -20000, 10000, 0});
  EXPECT_EQ(keys.next_monitor_reading(), r0);
  EXPECT_EQ(keys.next_monitor_reading(), r1);
  (void)keys.next_frame(10000);
  EXPECT_EQ(keys.next_monitor_reading(), after0);
  EXPECT_EQ(keys.next_monitor_reading(), after1);
  // After a frame at another exposure, other readings.
  gantry.move({40000, -20000, 10000, 0});
  (void)keys.next_frame(5000);
  EXPECT_NE(keys.next_monitor_reading(), after0);
}

TEST(NoiseKeys, PeekCountsNothing) {
  FakeGantry gantry;
  NoiseKeys keys(gantry.reader());
  (void)keys.next_frame(10000);
  EXPECT_EQ(keys.peek().index, 1u);
  EXPECT_EQ(keys.peek().index, 1u);
  EXPECT_EQ(keys.next_frame(10000).index, 1u);
  gantry.move({1, 2, 3, 4});
  EXPECT_EQ(keys.peek().index, 0u);
  EXPECT_EQ(keys.peek().pose, NoiseKeys::pose_key({1, 2, 3, 4}));
}

}  // namespace
}  // namespace gonio::sim
