// The simulated axis's physics, stepped through a fast clock: profiles, homing, switches
// and faults. These are the behaviours every driver test relies on.
#include "gonio/sim/axis_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "test_env.h"

namespace gonio::sim {
namespace {

using testing::wait_until;

AxisPhysics physics() {
  AxisPhysics p;
  p.max_velocity = 20000;
  p.max_accel = 40000;
  return p;
}

void home(AxisModel& m) {
  m.set_enabled(true);
  ASSERT_EQ(m.start_home(), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().homed; }, std::chrono::seconds(10)));
}

TEST(AxisModel, StartsUnhomedAndRefusesMovesUntilHomed) {
  SimClock clock(TimeScale(50));
  AxisModel m(clock, physics());
  auto s = m.snapshot();
  EXPECT_FALSE(s.homed);
  EXPECT_FALSE(s.enabled);
  EXPECT_EQ(s.actual, 0);  // the host frame is arbitrary before homing
  EXPECT_EQ(m.start_move(1000, 1000, 1000), AxisRefusal::kNotEnabled);
  m.set_enabled(true);
  EXPECT_EQ(m.start_move(1000, 1000, 1000), AxisRefusal::kNotHomed);
  home(m);
  s = m.snapshot();
  EXPECT_EQ(s.actual, 0);  // the home switch reads 0
  EXPECT_EQ(s.move_count, 1);
}

TEST(AxisModel, TrapezoidTakesTheTimeOfItsProfile) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  // 30° at 20°/s and 40°/s²: 0.5 s accelerating, 1 s cruising, 0.5 s braking = 2 s.
  const double t0 = clock.now();
  ASSERT_EQ(m.start_move(30000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().move_count == 2; }, std::chrono::seconds(10),
                         std::chrono::milliseconds(1)));
  const double took = clock.now() - t0;
  EXPECT_GT(took, 2.0);
  EXPECT_LT(took, 2.0 + 0.2);  // settling of the servo lag, and polling granularity
  EXPECT_NEAR(static_cast<double>(m.snapshot().actual), 30000, 2);
}

TEST(AxisModel, RetargetingMidMoveReversesSmoothly) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  ASSERT_EQ(m.start_move(50000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().actual > 10000; }, std::chrono::seconds(10)));
  ASSERT_EQ(m.start_move(-5000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().in_position; }, std::chrono::seconds(10)));
  EXPECT_NEAR(static_cast<double>(m.snapshot().actual), -5000, 2);
}

TEST(AxisModel, EncoderIsQuantised) {
  SimClock clock(TimeScale(50));
  AxisPhysics p = physics();
  p.encoder_step = 10;
  AxisModel m(clock, p);
  home(m);
  ASSERT_EQ(m.start_move(1234, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return !m.snapshot().moving; }, std::chrono::seconds(10)));
  EXPECT_EQ(m.snapshot().actual % 10, 0);
}

TEST(AxisModel, StallRaisesFollowingError) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  m.inject_stall();
  ASSERT_EQ(m.start_move(30000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().fault != AxisFault::kNone; },
                         std::chrono::seconds(10)));
  auto s = m.snapshot();
  EXPECT_EQ(s.fault, AxisFault::kFollowingError);
  EXPECT_TRUE(s.following_error);
  EXPECT_FALSE(s.moving);
  EXPECT_EQ(m.start_move(0, 20000, 40000), AxisRefusal::kFaulted);
  m.clear_injections();
  m.reset_fault();
  EXPECT_EQ(m.snapshot().fault, AxisFault::kNone);
  EXPECT_EQ(m.start_move(0, 20000, 40000), AxisRefusal::kNone);
}

TEST(AxisModel, LimitSwitchStopsAndOnlyAllowsBackingOff) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  m.inject_limit_after(-3000);
  ASSERT_EQ(m.start_move(-20000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().fault != AxisFault::kNone; },
                         std::chrono::seconds(10)));
  auto s = m.snapshot();
  EXPECT_EQ(s.fault, AxisFault::kLimitNegative);
  EXPECT_TRUE(s.limit_negative);
  EXPECT_NEAR(static_cast<double>(s.actual), -3000, 2);
  m.reset_fault();
  EXPECT_EQ(m.start_move(-5000, 20000, 40000), AxisRefusal::kLimit);
  EXPECT_EQ(m.start_move(1000, 20000, 40000), AxisRefusal::kNone);
}

TEST(AxisModel, QuickStopBrakesHardAndDisables) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  ASSERT_EQ(m.start_move(100000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().velocity >= 19999; }, std::chrono::seconds(10),
                         std::chrono::milliseconds(1)));
  const auto at_stop = m.snapshot().actual;
  m.quick_stop();
  ASSERT_TRUE(wait_until([&] { return !m.snapshot().moving; }, std::chrono::seconds(10)));
  auto s = m.snapshot();
  // v²/(2a) at the quick-stop deceleration: 20000² / 800000 = 500 counts, plus lag.
  EXPECT_LT(s.actual - at_stop, 1500);
  EXPECT_EQ(s.fault, AxisFault::kQuickStop);
  EXPECT_FALSE(s.enabled);
}

TEST(AxisModel, StictionLeavesTheAxisShortButInPosition) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  m.inject_stiction(20, 1);
  ASSERT_EQ(m.start_move(10000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().move_count == 2; }, std::chrono::seconds(10)));
  auto s = m.snapshot();
  EXPECT_TRUE(s.in_position);
  EXPECT_GT(std::abs(static_cast<double>(s.actual) - 10000), 10);
  // The next move is free of it.
  ASSERT_EQ(m.start_move(10000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return std::abs(m.snapshot().actual - 10000) <= 2; },
                         std::chrono::seconds(10)));
}

// A quick stop followed at once by a disable (what a drive does with QUICK_STOP and ENABLE
// in one control write) must not leave a disable-at-rest pending for the next move.
TEST(AxisModel, QuickStopThenDisableLeavesTheNextHomingEnabled) {
  SimClock clock(TimeScale(20));
  AxisModel m(clock, physics());
  home(m);
  ASSERT_EQ(m.start_move(30000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().actual > 100; }, std::chrono::seconds(5),
                         std::chrono::milliseconds(1)));
  m.quick_stop();
  m.set_enabled(false);
  EXPECT_EQ(m.snapshot().fault, AxisFault::kQuickStop);
  m.reset_fault();
  home(m);
  const AxisSnapshot s = m.snapshot();
  EXPECT_TRUE(s.enabled);
  EXPECT_EQ(s.fault, AxisFault::kNone);
  ASSERT_EQ(m.start_move(-5000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().move_count == s.move_count + 1; },
                         std::chrono::seconds(5)));
  EXPECT_TRUE(m.snapshot().enabled);
  EXPECT_NEAR(static_cast<double>(m.snapshot().actual), -5000, 2);
}

// Once a move completes (in position after its profile), the servo holds the commanded
// position exactly: where the axis rests does not depend on when, or how often, the model
// was polled, even with a servo lag slow enough that the first-order approach would still
// be creeping (docs/simulator.md, "Determinism").
TEST(AxisModel, HoldsExactlyTheCommandedPositionOnceInPosition) {
  SimClock clock(TimeScale(20));
  AxisPhysics p = physics();
  p.servo_lag_s = 0.05;            // 10 times the default: ~100 counts behind when the profile ends
  p.following_error_limit = 5000;  // v·lag = 1000 counts at full speed
  AxisModel polled(clock, p);
  AxisModel idle(clock, p);
  home(polled);
  home(idle);
  EXPECT_EQ(polled.snapshot().true_position, 0.0);  // the home switch, exactly
  ASSERT_EQ(polled.start_move(12345, 20000, 40000), AxisRefusal::kNone);
  ASSERT_EQ(idle.start_move(12345, 20000, 40000), AxisRefusal::kNone);
  // One polled every millisecond of wall time, the other not at all until the first is done.
  ASSERT_TRUE(wait_until([&] { return polled.snapshot().move_count == 2; },
                         std::chrono::seconds(10), std::chrono::milliseconds(1)));
  AxisSnapshot s = polled.snapshot();
  EXPECT_TRUE(s.in_position);
  EXPECT_EQ(s.true_position, 12345.0);
  EXPECT_EQ(s.actual, 12345);
  ASSERT_TRUE(
      wait_until([&] { return idle.snapshot().move_count == 2; }, std::chrono::seconds(10)));
  EXPECT_EQ(idle.snapshot().true_position, 12345.0);
  // It stays there.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(polled.snapshot().true_position, 12345.0);
  EXPECT_EQ(idle.snapshot().true_position, 12345.0);
}

// The commands a drive accepted, for the simulator's noise keys: every move (also one to
// where the axis already is) and every homing; a refused command is not one.
TEST(AxisModel, CountsAcceptedMoveAndHomeCommands) {
  SimClock clock(TimeScale(50));
  AxisModel m(clock, physics());
  EXPECT_EQ(m.snapshot().commands, 0u);
  EXPECT_EQ(m.start_move(1000, 1000, 1000), AxisRefusal::kNotEnabled);
  EXPECT_EQ(m.start_home(), AxisRefusal::kNotEnabled);
  EXPECT_EQ(m.snapshot().commands, 0u);
  home(m);
  EXPECT_EQ(m.snapshot().commands, 1u);
  ASSERT_EQ(m.start_move(2000, 20000, 40000), AxisRefusal::kNone);
  ASSERT_TRUE(wait_until([&] { return m.snapshot().move_count == 2; }, std::chrono::seconds(10)));
  ASSERT_EQ(m.start_move(2000, 20000, 40000), AxisRefusal::kNone);  // zero length
  AxisSnapshot s = m.snapshot();
  EXPECT_EQ(s.commands, 3u);
  EXPECT_EQ(s.target, 2000);
  m.set_stop_held(true);
  EXPECT_EQ(m.start_move(3000, 20000, 40000), AxisRefusal::kStopHeld);
  EXPECT_EQ(m.snapshot().commands, 3u);
}

}  // namespace
}  // namespace gonio::sim
