// The motion layer's promises (EPICS motor record semantics, docs/motion.md) checked in
// process against a FakeAxis (drivers/fake): soft limits, deadband, retries, timeout,
// backlash take-out, settle, no move before homing, and the driver's faults with their
// cause. axis_motion_test.cc checks the same promises against gonio-sim's Modbus axis.
// The fake moves in the instrument time of a clock scaled as the motion layer's, so every
// duration below is instrument seconds, run kScale times faster.
#include "gonio/motion/axis_motion.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "gonio/drivers/fake_axis.h"
#include "motion_rig.h"
#include "test_env.h"

namespace gonio::motion {
namespace {

using drivers::FakeAxis;
using drivers::FakeAxisOptions;
using drivers::FakeClock;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

constexpr double kScale = 50.0;

// ---- the fake itself, stepped on a manual clock ----------------------------------------

TEST(FakeAxis, MovesOnATrapezoidAndCountsTheMovesThatEnd) {
  auto clock = FakeClock::manual();
  FakeAxis axis(FakeAxisOptions{.name = "tilt", .start_enabled = true}, clock);
  // 30° at 20 °/s, 40 °/s²: 0.5 s ramps, 1 s of cruise, 2 s in all.
  ASSERT_TRUE(axis.start_move(30, {20, 40}));
  clock->advance(0.25);
  EXPECT_DOUBLE_EQ(axis.true_position_deg(), 1.25);  // a t²/2
  clock->advance(0.75);
  EXPECT_DOUBLE_EQ(axis.true_position_deg(), 15);  // 5 of ramp, 10 of cruise
  EXPECT_TRUE(axis.status()->moving);
  EXPECT_EQ(axis.status()->move_count, 0u);
  clock->advance(1.0);
  auto s = axis.status();
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->moving);
  EXPECT_TRUE(s->in_position);
  EXPECT_DOUBLE_EQ(s->encoder_deg, 30);
  EXPECT_EQ(s->move_count, 1u);
  // A stop at full speed decelerates at the move's acceleration: v²/2a = 5° further.
  ASSERT_TRUE(axis.start_move(0, {20, 40}));
  clock->advance(1.0);
  ASSERT_TRUE(axis.stop());
  clock->advance(0.25);
  EXPECT_DOUBLE_EQ(axis.true_position_deg(), 15 - 5 + 1.25);
  clock->advance(1.0);
  s = axis.status();
  EXPECT_FALSE(s->moving);
  EXPECT_FALSE(s->in_position);
  EXPECT_DOUBLE_EQ(s->encoder_deg, 10);
  EXPECT_EQ(s->move_count, 1u);  // a stopped move is not counted
}

TEST(FakeAxis, KnobsFailCallsFaultAndStall) {
  auto clock = FakeClock::manual();
  FakeAxis axis(FakeAxisOptions{.name = "tilt", .start_enabled = true}, clock);
  ASSERT_TRUE(axis.start_move(30, {20, 40}));
  axis.stop_answering(ErrorCode::kIo);
  clock->advance(1.0);
  auto s = axis.status();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kIo);
  EXPECT_EQ(s.error().message, "fake axis tilt: no reply (the fake stopped answering)");
  EXPECT_FALSE(axis.stop());  // not obeyed: the link is lost, the move carries on
  clock->advance(1.0);
  EXPECT_DOUBLE_EQ(axis.true_position_deg(), 30);
  ASSERT_EQ(axis.count("stop"), 1);
  EXPECT_FALSE(axis.commands().back().answered);
  axis.answer_again();
  // A stall 3° into the next move stops it there with a following error.
  axis.stall_after(3);
  ASSERT_TRUE(axis.start_move(40, {20, 40}));
  clock->advance(5);
  s = axis.status();
  EXPECT_TRUE(s->fault && s->following_error && !s->moving);
  EXPECT_DOUBLE_EQ(s->encoder_deg, 33);
  EXPECT_FALSE(axis.start_move(0, {20, 40}));  // refused in fault
  ASSERT_TRUE(axis.reset_fault());
  axis.inject_fault(0x4210, "over-temperature");
  s = axis.status();
  EXPECT_EQ(s->fault_code, 0x4210);
  EXPECT_EQ(s->fault_text, "over-temperature");
}

// ---- AxisMotion over a fake -------------------------------------------------------------

class AxisMotionUnit : public ::testing::Test {
 protected:
  static AxisMotionOptions options() {
    AxisMotionOptions o = testing::axis_options(kScale);
    // Generous, so that a test thread descheduled on a busy machine never times out: the
    // timeout test sets its own.
    o.timeout_extra_s = 5;
    return o;
  }
  static FakeAxisOptions fake_options() {
    FakeAxisOptions f;
    f.name = "light";
    f.homing_velocity_dps = 40;
    f.homing_accel_dps2 = 80;
    return f;
  }
  // The motion layer over a new fake, which fake_ points to (the AxisMotion owns it).
  std::unique_ptr<AxisMotion> make(AxisMotionOptions o = options(),
                                   FakeAxisOptions f = fake_options()) {
    auto fake = std::make_unique<FakeAxis>(f, clock_);
    fake_ = fake.get();
    return std::make_unique<AxisMotion>(std::move(fake), o);
  }
  std::unique_ptr<AxisMotion> make_homed(AxisMotionOptions o = options(),
                                         FakeAxisOptions f = fake_options()) {
    auto axis = make(o, f);
    auto homed = axis->home();
    EXPECT_TRUE(homed) << homed.error().message;
    return axis;
  }
  // The targets of the start_move commands the fake received.
  std::vector<double> move_targets() const {
    std::vector<double> targets;
    for (const auto& c : fake_->commands())
      if (c.what == "start_move") targets.push_back(c.target_deg);
    return targets;
  }
  // Runs `knob` on another thread once the fake's true position has passed `deg` (upwards).
  std::thread when_past(double deg, std::function<void()> knob) {
    return std::thread([this, deg, knob = std::move(knob)] {
      EXPECT_TRUE(testing::wait_until([&] { return fake_->true_position_deg() > deg; }, 10s, 1ms));
      knob();
    });
  }

  std::shared_ptr<FakeClock> clock_ = FakeClock::scaled(TimeScale(kScale));
  FakeAxis* fake_ = nullptr;
};

TEST_F(AxisMotionUnit, RefusesMovesBeforeHoming) {
  auto axis = make();
  auto r = axis->move_to(10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotReady);
  EXPECT_EQ(r.error().message, "axis light: not homed: home it before moving");
  EXPECT_EQ(fake_->count("start_move"), 0);  // the fake would have moved
  ASSERT_TRUE(axis->home());
  EXPECT_TRUE(axis->move_to(10));
}

TEST_F(AxisMotionUnit, RefusesAMoveOfADisabledAxis) {
  FakeAxisOptions f = fake_options();
  f.start_homed = true;
  auto axis = make(options(), f);
  auto r = axis->move_to(10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotReady);
  EXPECT_THAT(r.error().message, HasSubstr("axis light: not enabled"));
  EXPECT_EQ(fake_->count("start_move"), 0);
}

TEST_F(AxisMotionUnit, HomesFromWhereverItIs) {
  FakeAxisOptions f = fake_options();
  f.power_on_deg = 37;
  auto axis = make(options(), f);
  auto homed = axis->home();
  ASSERT_TRUE(homed) << homed.error().message;
  EXPECT_TRUE(axis->homed());
  EXPECT_DOUBLE_EQ(fake_->true_position_deg(), 0);
  EXPECT_EQ(fake_->count("enable"), 1);
  EXPECT_EQ(fake_->count("start_home"), 1);
}

TEST_F(AxisMotionUnit, HomingThatDoesNotFinishTimesOutAndStops) {
  AxisMotionOptions o = options();
  o.home_timeout_s = 2;
  FakeAxisOptions f = fake_options();
  f.power_on_deg = 30;
  f.homing_velocity_dps = 1;  // 30 s to the switch
  auto axis = make(o, f);
  auto r = axis->home();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_EQ(r.error().message, "axis light: homing did not finish within 2.0 s");
  EXPECT_EQ(fake_->count("stop"), 1);
  EXPECT_TRUE(testing::wait_until([&] { return !fake_->moving(); }, 5s));
  EXPECT_FALSE(axis->homed());
}

TEST_F(AxisMotionUnit, AFaultDuringHomingIsReportedWithItsCause) {
  FakeAxisOptions f = fake_options();
  f.power_on_deg = -30;
  auto axis = make(options(), f);
  fake_->stall_after(5);
  auto r = axis->home();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceFault);
  EXPECT_EQ(r.error().message, "axis light: fault during homing: following error (code 257)");
}

TEST_F(AxisMotionUnit, RefusesTargetsBeyondTheSoftLimitsBeforeAnythingMoves) {
  auto axis = make_homed();
  testing::expect_refused_beyond_soft_limits(*axis);
  auto r = axis->move_to(std::nan(""));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(fake_->count("start_move"), 0);
}

TEST_F(AxisMotionUnit, RefusesABacklashTakeOutBeyondTheSoftLimit) {
  AxisMotionOptions o = options();
  o.backlash_deg = -2;  // every move ends with a 2° approach from above
  auto axis = make_homed(o);
  auto r = axis->move_to(169);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  EXPECT_THAT(r.error().message, HasSubstr("the backlash take-out of the move to 169.000° "
                                           "starts at 171.000°, beyond the soft limit"));
  EXPECT_EQ(fake_->count("start_move"), 0);
}

TEST_F(AxisMotionUnit, AContinuousAxisHasNoSoftLimits) {
  AxisMotionOptions o = options();
  o.continuous = true;
  o.velocity_dps = 200;
  o.accel_dps2 = 400;
  auto axis = make_homed(o);
  auto r = axis->move_to(400);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NEAR(r->final_deg, 400, o.deadband_deg);
}

TEST_F(AxisMotionUnit, AMoveEndsWithinTheDeadbandAfterItsProfileAndTheSettle) {
  auto axis = make_homed();
  auto r = axis->move_to(33.3);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r->final_deg, 33.3);
  EXPECT_EQ(r->attempts, 1);
  EXPECT_EQ(move_targets(), std::vector<double>{33.3});
  // 33.3° at 20 °/s, 40 °/s²: 2.165 s of profile, then the 0.2 s settle.
  EXPECT_GE(r->duration_s, 2.165 + 0.2);
  EXPECT_LT(r->duration_s, 2.165 + 0.2 + 4.0);  // loose: 4 s are 80 ms of wall time
}

TEST_F(AxisMotionUnit, AnEndWithinTheDeadbandIsNotRetried) {
  auto axis = make_homed();
  fake_->miss_next_moves(1, 0.004);  // deadband 0.005°
  auto r = axis->move_to(10);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->attempts, 1);
  EXPECT_NEAR(r->error_deg, -0.004, 1e-9);
}

TEST_F(AxisMotionUnit, AMissedMoveIsRetriedThenSucceeds) {
  auto axis = make_homed();
  fake_->miss_next_moves(1, 0.02);
  auto r = axis->move_to(10);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->attempts, 2);
  EXPECT_EQ(move_targets(), (std::vector<double>{10, 10}));
  EXPECT_DOUBLE_EQ(r->final_deg, 10);
}

TEST_F(AxisMotionUnit, APersistentMissIsReportedAfterTheRetries) {
  auto axis = make_homed();
  fake_->miss_next_moves(100, 0.02);
  auto r = axis->move_to(10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kMissed);
  EXPECT_EQ(r.error().message,
            "axis light: missed 10.0000°: encoder at 9.9800° (off by -0.0200°, deadband "
            "0.0050°) after 3 attempts");
  EXPECT_EQ(fake_->count("start_move"), 3);  // retries = 2
}

TEST_F(AxisMotionUnit, AnEncoderOffsetIsAMissedMove) {
  auto axis = make_homed();
  fake_->set_encoder_offset(0.05);
  auto r = axis->move_to(10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kMissed);
  EXPECT_THAT(r.error().message, HasSubstr("encoder at 10.0500°"));
}

TEST_F(AxisMotionUnit, WithoutAMoveCounterAMoveStillEndsAndAMissIsRetried) {
  FakeAxisOptions f = fake_options();
  f.has_move_count = false;
  auto axis = make_homed(options(), f);
  fake_->miss_next_moves(1, 0.02);
  auto r = axis->move_to(-25);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->attempts, 2);
  EXPECT_DOUBLE_EQ(r->final_deg, -25);
}

TEST_F(AxisMotionUnit, AMoveSlowerThanItsProfileTimesOutAndIsStopped) {
  AxisMotionOptions o = options();
  o.timeout_extra_s = 0.2;
  o.retries = 0;
  auto axis = make_homed(o);
  fake_->set_velocity_limit(2);  // although 20 °/s is asked for
  auto r = axis->move_to(30);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  // 30° at 20 °/s, 40 °/s²: 2 s of profile; 1.5 × 2 s + 0.2 s.
  EXPECT_THAT(r.error().message,
              HasSubstr("axis light: the move to 30.000° did not finish within 3.20 s "
                        "(profile 2.00 s)"));
  EXPECT_EQ(fake_->count("stop"), 1);
  EXPECT_TRUE(testing::wait_until([&] { return !fake_->moving(); }, 5s));
  EXPECT_LT(fake_->true_position_deg(), 10);
}

TEST_F(AxisMotionUnit, TheSettleTimeRunsAfterTheAxisIsInPosition) {
  AxisMotionOptions o = options();
  o.settle_s = 1.0;
  auto axis = make_homed(o);
  ASSERT_TRUE(axis->begin_move(5));
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> settling_since;
  const MoveState st = testing::step_move(*axis, [&](MoveState now) {
    if (now == MoveState::kSettling && !settling_since) {
      settling_since = Clock::now();
      EXPECT_FALSE(fake_->moving());
      EXPECT_DOUBLE_EQ(fake_->true_position_deg(), 5);
    }
  });
  ASSERT_EQ(st, MoveState::kDone) << axis->last_error().message;
  ASSERT_TRUE(settling_since);
  EXPECT_GE(o.time_scale.to_instrument(Clock::now() - *settling_since), 1.0);
  // 5° at 20 °/s, 40 °/s²: a triangle of 2√(5/40) = 0.707 s, then the settle.
  EXPECT_GE(axis->report().duration_s, 0.707 + 1.0);
}

TEST_F(AxisMotionUnit, BacklashTakeOutApproachesFromItsSide) {
  AxisMotionOptions o = options();
  o.backlash_deg = 1.0;  // always end with a positive-going approach of 1°
  auto axis = make_homed(o);
  ASSERT_TRUE(axis->move_to(10));
  // A negative move overshoots to 4° then comes back up to 5°.
  ASSERT_TRUE(axis->begin_move(5));
  double lowest = 1e9;
  const MoveState st = testing::step_move(
      *axis, [&](MoveState) { lowest = std::min(lowest, fake_->true_position_deg()); });
  ASSERT_EQ(st, MoveState::kDone) << axis->last_error().message;
  // Sampled at the polls, so the lowest seen may be just after the turn at 4° (the next leg
  // had begun under a slow build): never below the take-out point, and well below the target.
  EXPECT_GE(lowest, 4.0 - 1e-9);
  EXPECT_LT(lowest, 4.5);
  EXPECT_DOUBLE_EQ(fake_->true_position_deg(), 5.0);
  // A positive move longer than the take-out goes straight.
  ASSERT_TRUE(axis->move_to(20));
  EXPECT_EQ(move_targets(), (std::vector<double>{10, 4, 5, 20}));
}

TEST_F(AxisMotionUnit, AStallMidMoveIsAFaultWithItsCause) {
  auto axis = make_homed();
  fake_->stall_after(10);
  auto r = axis->move_to(40);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceFault);
  EXPECT_EQ(r.error().message,
            "axis light: following error (following error: stall?) (code 257) during the move "
            "to 40.000°, encoder at 10.000°");
  EXPECT_EQ(fake_->count("start_move"), 1);  // a fault is never retried
  // A later move is refused until the fault is reset.
  r = axis->move_to(0);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("axis light: in fault: following error (code 257)"));
  EXPECT_EQ(fake_->count("start_move"), 1);
  ASSERT_TRUE(axis->reset_fault());
  EXPECT_TRUE(axis->move_to(0));
}

TEST_F(AxisMotionUnit, ADriveFaultFromAnotherThreadEndsTheMoveWithItsCode) {
  auto axis = make_homed();
  std::thread knob = when_past(5, [&] { fake_->inject_fault(0x4210, "over-temperature"); });
  auto r = axis->move_to(40);
  knob.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceFault);
  EXPECT_THAT(r.error().message,
              HasSubstr("axis light: over-temperature (code 16912) during the move to 40.000°"));
  EXPECT_LT(fake_->true_position_deg(), 39);
}

TEST_F(AxisMotionUnit, ALimitSwitchIsAFaultThatSaysWhichOne) {
  FakeAxisOptions f = fake_options();
  f.limit_positive_deg = 25;
  auto axis = make_homed(options(), f);
  auto r = axis->move_to(40);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceFault);
  EXPECT_EQ(r.error().message,
            "axis light: limit switch (positive limit switch) (code 258) during the move to "
            "40.000°, encoder at 25.000°");
}

TEST_F(AxisMotionUnit, ADriverThatStopsAnsweringMidMoveFailsTheMoveWithItsError) {
  auto axis = make_homed();
  std::thread knob = when_past(5, [&] { fake_->stop_answering(ErrorCode::kTimeout); });
  auto r = axis->move_to(40);
  knob.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_EQ(r.error().message, "fake axis light: no reply (the fake stopped answering)");
  EXPECT_EQ(fake_->count("start_move"), 1);
}

TEST_F(AxisMotionUnit, ARefusedCommandIsTheMovesError) {
  auto axis = make_homed();
  fake_->refuse_commands(true);
  auto r = axis->move_to(10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kRefused);
  EXPECT_EQ(r.error().message, "fake axis light: start_move refused (the fake refuses commands)");
  EXPECT_EQ(axis->state(), MoveState::kFailed);
  fake_->refuse_commands(false);
  EXPECT_TRUE(axis->move_to(10));
}

// A drive whose emergency stop does not latch (Zaber's estop): the motion layer's latch keeps
// it stopped; the move is never retried or restarted.
TEST_F(AxisMotionUnit, AnEmergencyStopFromAnotherThreadLatches) {
  FakeAxisOptions f = fake_options();
  f.estop_faults = false;
  auto axis = make_homed(options(), f);
  std::thread knob = when_past(10, [&] { EXPECT_TRUE(axis->emergency_stop()); });
  auto r = axis->move_to(120);
  knob.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kStopped);
  EXPECT_THAT(r.error().message, HasSubstr("axis light: emergency stop is latched"));
  const double stopped_at = fake_->true_position_deg();
  EXPECT_LT(stopped_at, 100);
  std::this_thread::sleep_for(TimeScale(kScale).to_wall(1.0));
  EXPECT_DOUBLE_EQ(fake_->true_position_deg(), stopped_at);
  auto again = axis->move_to(30);
  ASSERT_FALSE(again);
  EXPECT_THAT(again.error().message, HasSubstr("emergency stop is latched"));
  EXPECT_EQ(fake_->count("start_move"), 1);
  ASSERT_TRUE(axis->home());
  auto after = axis->move_to(30);
  EXPECT_TRUE(after) << after.error().message;
}

}  // namespace
}  // namespace gonio::motion
