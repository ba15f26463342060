#include "gonio/sim/axis_model.h"

#include <algorithm>
#include <cmath>

namespace gonio::sim {

const char* to_string(AxisFault fault) {
  switch (fault) {
    case AxisFault::kNone: return "none";
    case AxisFault::kFollowingError: return "following error";
    case AxisFault::kLimitPositive: return "positive limit";
    case AxisFault::kLimitNegative: return "negative limit";
    case AxisFault::kOverTemperature: return "over-temperature";
    case AxisFault::kQuickStop: return "quick stop";
    case AxisFault::kWatchdog: return "communication watchdog";
  }
  return "unknown";
}

AxisModel::AxisModel(const SimClock& clock, AxisPhysics physics)
    : clock_(clock),
      physics_(physics),
      cmd_(physics.power_on_position),
      actual_(physics.power_on_position),
      offset_(physics.power_on_position),
      limit_negative_(physics.limit_negative),
      limit_positive_(physics.limit_positive),
      limits_active_(physics.has_limits) {
  t_ = clock_.now();
}

void AxisModel::profile_state(double t, double* p, double* v) const {
  const Profile& prof = *profile_;
  for (int i = 0; i < prof.count; ++i) {
    const Segment& s = prof.seg[i];
    const double tau = t - s.t0;
    if (tau <= s.duration || i == prof.count - 1) {
      const double tc = std::clamp(tau, 0.0, s.duration);
      *p = s.p0 + s.v0 * tc + 0.5 * s.a * tc * tc;
      *v = s.v0 + s.a * tc;
      return;
    }
  }
}

// Plans a trapezoidal (or triangular) profile from the current commanded state
// (cmd_, cmd_v_) to `target_raw`, with peak speed `vmax` and acceleration `accel`.
void AxisModel::plan_locked(double t, double target_raw, double vmax, double accel) {
  Profile prof;
  prof.target = target_raw;
  double p = cmd_;
  double v = cmd_v_;
  double tc = t;
  auto push = [&](double a, double duration) {
    if (duration <= 0) return;
    prof.seg[prof.count++] = Segment{tc, p, v, a, duration};
    p += v * duration + 0.5 * a * duration * duration;
    v += a * duration;
    tc += duration;
  };
  double d = target_raw - p;
  // Moving away from the target, or too fast to stop before it: come to rest first.
  if (v != 0 && (v * d < 0 || v * v / (2 * accel) > std::abs(d))) {
    push(v > 0 ? -accel : accel, std::abs(v) / accel);
    v = 0;
    d = target_raw - p;
  }
  const double s = d >= 0 ? 1.0 : -1.0;
  const double dist = std::abs(d);
  double v0 = std::abs(v);
  if (v0 > vmax) {  // slow to the new ceiling first
    push(-s * accel, (v0 - vmax) / accel);
    v0 = vmax;
  }
  const double remaining = std::abs(target_raw - p);
  const double full = (2 * vmax * vmax - v0 * v0) / (2 * accel);
  double vpeak = vmax;
  if (full > remaining) vpeak = std::sqrt(std::max(0.0, (2 * accel * remaining + v0 * v0) / 2));
  vpeak = std::max(vpeak, v0);
  const double accel_dist = (vpeak * vpeak - v0 * v0) / (2 * accel);
  const double decel_dist = vpeak * vpeak / (2 * accel);
  const double cruise = std::max(0.0, remaining - accel_dist - decel_dist);
  push(s * accel, (vpeak - v0) / accel);
  if (vpeak > 0) push(0, cruise / vpeak);
  push(-s * accel, vpeak / accel);
  (void)dist;
  prof.t_end = tc;
  if (prof.count == 0) {  // zero-length move
    prof.seg[prof.count++] = Segment{t, target_raw, 0, 0, 0};
    prof.t_end = t;
  }
  profile_ = prof;
}

void AxisModel::enter_fault_locked(AxisFault fault) {
  fault_ = fault;
  profile_.reset();
  homing_ = false;
  awaiting_settle_ = false;
  cmd_ = actual_;
  cmd_v_ = 0;
  if (fault == AxisFault::kQuickStop || fault == AxisFault::kWatchdog) enabled_ = false;
}

void AxisModel::complete_locked() {
  awaiting_settle_ = false;
  ++move_count_;
  if (homing_) {
    homing_ = false;
    homed_ = true;
    offset_ = 0;  // the home switch is raw 0: reading 0 there from now on
  }
  // In position: the servo holds the commanded position exactly (the header says why).
  if (!stuck_) actual_ = cmd_;
}

void AxisModel::step_locked(double t) {
  const double dt = t - t_;
  t_ = t;
  if (profile_) {
    profile_state(t, &cmd_, &cmd_v_);
    if (t >= profile_->t_end) {
      cmd_ = profile_->target;
      cmd_v_ = 0;
      profile_.reset();
      if (disable_after_stop_) {
        disable_after_stop_ = false;
        enabled_ = false;
      }
    }
  }
  if (!(stalled_ && (profile_ || awaiting_settle_)) && enabled_) {
    const double error = cmd_ - actual_;
    if (!profile_ && awaiting_settle_ && !stuck_ && stiction_moves_ > 0) {
      // The profile has ended: the axis sticks short of the target until the next move.
      stuck_ = true;
      --stiction_moves_;
      actual_ = cmd_ - (error >= 0 ? 1.0 : -1.0) * stiction_counts_;
    }
    if (!stuck_) actual_ += error * (1 - std::exp(-dt / physics_.servo_lag_s));
  }
  if (fault_ != AxisFault::kNone) return;
  if (std::abs(cmd_ - actual_) > physics_.following_error_limit) {
    enter_fault_locked(AxisFault::kFollowingError);
    return;
  }
  if (limits_active_) {
    const double heading = cmd_ - actual_ + cmd_v_;
    if (actual_ >= limit_positive_ && heading > 0) {
      actual_ = limit_positive_;
      enter_fault_locked(AxisFault::kLimitPositive);
      return;
    }
    if (actual_ <= limit_negative_ && heading < 0) {
      actual_ = limit_negative_;
      enter_fault_locked(AxisFault::kLimitNegative);
      return;
    }
  }
  if (awaiting_settle_ && !profile_) {
    const double target_raw = homing_ ? 0.0 : target_host_ + offset_;
    const double window = stuck_ ? stiction_counts_ + 1 : physics_.in_position_window;
    if (std::abs(target_raw - actual_) <= window) complete_locked();
  }
}

void AxisModel::advance_locked() {
  const double now = clock_.now();
  const bool idle =
      !profile_ && !awaiting_settle_ && (stuck_ || !enabled_ || std::abs(cmd_ - actual_) < 1e-9);
  if (idle) {
    t_ = std::max(t_, now);
    return;
  }
  while (t_ < now) step_locked(std::min(now, t_ + physics_.step_s));
}

AxisRefusal AxisModel::refusal_locked() const {
  if (fault_ != AxisFault::kNone) return AxisRefusal::kFaulted;
  if (!enabled_) return AxisRefusal::kNotEnabled;
  if (stop_held_) return AxisRefusal::kStopHeld;
  return AxisRefusal::kNone;
}

AxisSnapshot AxisModel::snapshot() {
  std::lock_guard lock(mutex_);
  advance_locked();
  AxisSnapshot s;
  s.enabled = enabled_;
  s.moving = profile_.has_value() || homing_;
  s.homing = homing_;
  s.homed = homed_;
  s.fault = fault_;
  s.following_error = fault_ == AxisFault::kFollowingError;
  s.limit_positive = limits_active_ && actual_ >= limit_positive_ - physics_.encoder_step;
  s.limit_negative = limits_active_ && actual_ <= limit_negative_ + physics_.encoder_step;
  s.target = target_host_;
  const double host = actual_ - offset_;
  s.actual = static_cast<std::int64_t>(std::llround(host / physics_.encoder_step) *
                                       static_cast<long long>(physics_.encoder_step));
  s.true_position = actual_;
  s.velocity = cmd_v_;
  s.in_position = !s.moving && !awaiting_settle_ && fault_ == AxisFault::kNone &&
                  std::abs(target_host_ - host) <=
                      (stuck_ ? stiction_counts_ + 1 : physics_.in_position_window);
  s.move_count = move_count_;
  s.commands = commands_;
  return s;
}

void AxisModel::set_enabled(bool on) {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (on == enabled_) return;
  // Either way a pending disable-at-rest of a quick stop is settled here; left set, it
  // would disable the axis at the end of its next move or homing.
  disable_after_stop_ = false;
  if (!on) {
    profile_.reset();
    homing_ = false;
    awaiting_settle_ = false;
    cmd_v_ = 0;
  }
  cmd_ = actual_;
  enabled_ = on;
}

AxisRefusal AxisModel::start_move(double target, double velocity, double accel) {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (auto r = refusal_locked(); r != AxisRefusal::kNone) return r;
  if (!homed_) return AxisRefusal::kNotHomed;
  const double raw = target + offset_;
  if (limits_active_ && ((actual_ >= limit_positive_ && raw > actual_) ||
                              (actual_ <= limit_negative_ && raw < actual_)))
    return AxisRefusal::kLimit;
  const double v = std::clamp(velocity, 1.0, physics_.max_velocity);
  const double a = std::clamp(accel, 1.0, physics_.max_accel);
  target_host_ = target;
  homing_ = false;
  stuck_ = false;
  plan_locked(t_, raw, v, a);
  awaiting_settle_ = true;
  ++commands_;
  return AxisRefusal::kNone;
}

AxisRefusal AxisModel::start_home() {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (auto r = refusal_locked(); r != AxisRefusal::kNone) return r;
  homing_ = true;
  homed_ = false;
  target_host_ = 0;
  plan_locked(t_, 0.0, physics_.homing_velocity, physics_.max_accel);
  awaiting_settle_ = true;
  ++commands_;
  return AxisRefusal::kNone;
}

void AxisModel::set_stop_held(bool held) {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (held && !stop_held_ && (profile_ || homing_)) {
    const double a = physics_.max_accel;
    const double stop_at = cmd_ + (cmd_v_ >= 0 ? 1 : -1) * cmd_v_ * cmd_v_ / (2 * a);
    plan_locked(t_, stop_at, std::max(std::abs(cmd_v_), 1.0), a);
    homing_ = false;
    awaiting_settle_ = false;
  }
  stop_held_ = held;
}

void AxisModel::stop() {
  set_stop_held(true);
  std::lock_guard lock(mutex_);
  stop_held_ = false;
}

void AxisModel::quick_stop() {
  std::lock_guard lock(mutex_);
  advance_locked();
  const double a = physics_.quick_stop_decel;
  if (profile_ || homing_) {
    const double stop_at = cmd_ + (cmd_v_ >= 0 ? 1 : -1) * cmd_v_ * cmd_v_ / (2 * a);
    plan_locked(t_, stop_at, std::max(std::abs(cmd_v_), 1.0), a);
  }
  homing_ = false;
  awaiting_settle_ = false;
  fault_ = AxisFault::kQuickStop;
  disable_after_stop_ = profile_.has_value();
  if (!disable_after_stop_) enabled_ = false;
}

void AxisModel::emergency_stop() { quick_stop(); }

void AxisModel::reset_fault() {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (profile_) return;  // still decelerating: a reset takes effect at rest
  fault_ = AxisFault::kNone;
  cmd_ = actual_;
  target_host_ = actual_ - offset_;
}

void AxisModel::inject_stall() {
  std::lock_guard lock(mutex_);
  advance_locked();
  stalled_ = true;
}

void AxisModel::inject_limit_after(double counts) {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (!physics_.has_limits) {
    // An axis without switches (a rotary stage) gets this one switch only.
    limit_positive_ = HUGE_VAL;
    limit_negative_ = -HUGE_VAL;
  }
  limits_active_ = true;
  if (counts >= 0) {
    limit_positive_ = actual_ + counts;
  } else {
    limit_negative_ = actual_ + counts;
  }
}

void AxisModel::inject_fault(AxisFault fault) {
  std::lock_guard lock(mutex_);
  advance_locked();
  if (fault == AxisFault::kQuickStop) {
    fault_ = fault;
    enabled_ = false;
    return;
  }
  enter_fault_locked(fault);
}

void AxisModel::inject_stiction(double counts, int moves) {
  std::lock_guard lock(mutex_);
  advance_locked();
  stiction_counts_ = counts;
  stiction_moves_ = moves;
}

void AxisModel::clear_injections() {
  std::lock_guard lock(mutex_);
  advance_locked();
  stalled_ = false;
  stiction_counts_ = 0;
  stiction_moves_ = 0;
  stuck_ = false;
  limit_negative_ = physics_.limit_negative;
  limit_positive_ = physics_.limit_positive;
  limits_active_ = physics_.has_limits;
}

}  // namespace gonio::sim
