// ControlStep: one control period end to end, closed loop on the unicycle plant: command
// handling, the obstacle stop, latched faults, fail-closed inputs and no allocation.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <vector>

#include "estimators/pose.hpp"
#include "rt/control_step.hpp"
#include "tests/rt/unicycle_plant.hpp"

// tests/support/counting_new.hpp is included once per binary (by another test); its per-thread
// counter is reachable from here through this declaration.
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn::rt {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr hal::TimeNs kPeriodNs = 10'000'000;  // 100 Hz
constexpr double kPeriodS = 0.01;

// Ranges to the walls of an open room (3 m away), optionally with a wall `ahead_m` in front.
void fill_scan(hal::ScanSample& s, double ahead_m) {
  s.beams = 360;
  for (std::uint32_t i = 0; i < s.beams; ++i) {
    const double a = std::remainder(2.0 * kPi * i / s.beams, 2.0 * kPi);
    s.angles_rad[i] = static_cast<float>(a);
    double r = 3.0;
    if (ahead_m > 0.0 && std::cos(a) > 1e-6) r = std::min(r, ahead_m / std::cos(a));
    s.ranges_m[i] = static_cast<float>(r);
  }
}

class ControlStepLoop {
 public:
  explicit ControlStepLoop(ControlStepParams p = {}, testing::UnicyclePlantParams plant = {},
                           double start_yaw = 0.0)
      : step_(p), plant_(plant, 0.0, 0.0, start_yaw), scan_(std::make_unique<hal::ScanSample>()) {
    fill_scan(*scan_, 0.0);
  }

  // One period: the scan is re-stamped "now" unless frozen, the plant integrates the output.
  StepOutput tick(std::optional<Command> cmd = std::nullopt) {
    if (!scan_frozen_) scan_->stamp_ns = now_;
    hal::BaseState base = plant_.base_state(now_);
    base.safety = safety_;
    if (odom_override_) base.odom = *odom_override_;
    const StepOutput out = step_.rt_step(now_, base, scan_present_ ? scan_.get() : nullptr, cmd);
    for (const Event& e : out.event_list()) events_.push_back(e);
    plant_.step(out.twist, kPeriodS);
    now_ += kPeriodNs;
    return out;
  }

  // Ticks until an event of `kind` for command `id` (or max_ticks); returns it.
  std::optional<Event> run_until(EventKind kind, std::uint32_t id, int max_ticks = 10'000) {
    for (int k = 0; k < max_ticks; ++k) {
      const StepOutput out = tick();
      for (const Event& e : out.event_list()) {
        if (e.kind == kind && e.command_id == id) return e;
      }
    }
    return std::nullopt;
  }

  ControlStep step_;
  testing::UnicyclePlant plant_;
  std::unique_ptr<hal::ScanSample> scan_;
  bool scan_present_ = true;
  bool scan_frozen_ = false;
  hal::SafetyFlags safety_;
  std::optional<hal::OdometrySample> odom_override_;
  hal::TimeNs now_ = 100'000'000'000;
  std::vector<Event> events_;
};

bool has_event(const StepOutput& out, EventKind kind, std::uint32_t id) {
  for (const Event& e : out.event_list()) {
    if (e.kind == kind && e.command_id == id) return true;
  }
  return false;
}

TEST(ControlStep, PivotAndForwardCompleteWithDoneEvents) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::pivot_to(1, kPi / 2));
  const auto pivoted = loop.run_until(EventKind::kDone, 1);
  ASSERT_TRUE(pivoted);
  EXPECT_NEAR(pivoted->yaw_rad, kPi / 2, ControllerParams{}.pivot_tolerance_rad);
  loop.tick(Command::forward(2, 0.43, kPi / 2));
  const auto moved = loop.run_until(EventKind::kDone, 2);
  ASSERT_TRUE(moved);
  EXPECT_NEAR(moved->travelled_m, 0.43, ControllerParams{}.forward_tolerance_m);
  EXPECT_NEAR(loop.plant_.y_m(), 0.43, 0.011);
  EXPECT_EQ(loop.step_.state().active, ActiveController::kNone);
}

// Yaws are relative to the first odometry pose (and to each reset): whatever the base reports at
// start is east.
TEST(ControlStep, OdometryFrameStartsEastAndResets) {
  ControlStepLoop loop({}, {}, 1.0);
  loop.tick();
  EXPECT_NEAR(loop.step_.state().pose.yaw_rad, 0.0, 1e-12);
  loop.tick(Command::pivot_to(1, kPi / 2));
  ASSERT_TRUE(loop.run_until(EventKind::kDone, 1));
  EXPECT_NEAR(loop.plant_.yaw_rad(), 1.0 + kPi / 2, ControllerParams{}.pivot_tolerance_rad);
  // Reset: the current heading becomes east.
  const StepOutput out = loop.tick(Command::reset_odometry_frame(2));
  EXPECT_TRUE(has_event(out, EventKind::kDone, 2));
  EXPECT_NEAR(loop.step_.state().pose.yaw_rad, 0.0, 1e-12);
  loop.tick();
  EXPECT_NEAR(loop.step_.state().pose.yaw_rad, 0.0, 1e-9);
  EXPECT_NEAR(loop.step_.state().pose.x_m, 0.0, 1e-9);
}

TEST(ControlStep, ForwardSpeedIsZeroOnTheFirstStepTheRegionIsBlocked) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::forward(7, 2.0, 0.0));
  for (int k = 0; k < 100; ++k) EXPECT_GT(loop.tick().twist.linear_mps, 0.0);
  fill_scan(*loop.scan_, 0.3);  // a wall appears 0.3 m ahead
  const StepOutput out = loop.tick();
  EXPECT_EQ(out.twist.linear_mps, 0.0);
  EXPECT_EQ(out.twist.angular_radps, 0.0);
  ASSERT_EQ(out.event_count, 1u);
  EXPECT_EQ(out.events[0].kind, EventKind::kBlocked);
  EXPECT_EQ(out.events[0].command_id, 7u);
  EXPECT_EQ(out.events[0].flags, fault::kObstacle);
  EXPECT_NEAR(out.events[0].travelled_m, loop.plant_.x_m(), 0.01);
  EXPECT_GT(out.events[0].travelled_m, 0.1);
  EXPECT_EQ(loop.step_.state().forward_verdict, ForwardVerdict::kObstacle);
  // A new forward towards a wall inside the footprint's reach at rest is blocked at once.
  fill_scan(*loop.scan_, 0.2);
  const StepOutput again = loop.tick(Command::forward(8, 1.0, 0.0));
  EXPECT_EQ(again.twist.linear_mps, 0.0);
  EXPECT_TRUE(has_event(again, EventKind::kBlocked, 8));
}

TEST(ControlStep, StaleScanForbidsForward) {
  ControlStepLoop loop;
  loop.tick();
  loop.scan_frozen_ = true;  // the LiDAR stops publishing
  loop.tick(Command::forward(3, 2.0, 0.0));
  std::optional<Event> blocked;
  bool moved_when_stale = false;
  for (int k = 0; k < 100 && !blocked; ++k) {
    const hal::TimeNs age = loop.now_ - loop.scan_->stamp_ns;
    const StepOutput out = loop.tick();
    const auto max_age = static_cast<hal::TimeNs>(loop.step_.params().obstacle.max_scan_age_s * 1e9);
    if (age > max_age && out.twist.linear_mps != 0.0) moved_when_stale = true;
    for (const Event& e : out.event_list()) {
      if (e.kind == EventKind::kBlocked) {
        blocked = e;
        EXPECT_GT(age, static_cast<hal::TimeNs>(loop.step_.params().obstacle.max_scan_age_s * 1e9));
        EXPECT_EQ(out.twist.linear_mps, 0.0);
      }
    }
  }
  EXPECT_FALSE(moved_when_stale);
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->flags, fault::kScanStale);
}

TEST(ControlStep, MissingScanForbidsForwardButNotPivot) {
  ControlStepLoop loop;
  loop.scan_present_ = false;
  loop.tick();
  const StepOutput out = loop.tick(Command::forward(4, 1.0, 0.0));
  EXPECT_EQ(out.twist.linear_mps, 0.0);
  ASSERT_TRUE(has_event(out, EventKind::kBlocked, 4));
  EXPECT_EQ(out.events[0].flags, fault::kNoScan);
  loop.tick(Command::pivot_to(5, -kPi / 2));
  EXPECT_LT(loop.tick().twist.angular_radps, 0.0);
  ASSERT_TRUE(loop.run_until(EventKind::kDone, 5));
  EXPECT_NEAR(loop.plant_.yaw_rad(), -kPi / 2, ControllerParams{}.pivot_tolerance_rad);
}

TEST(ControlStep, PivotStillTurnsInFrontOfAWall) {
  ControlStepLoop loop;
  fill_scan(*loop.scan_, 0.25);
  loop.tick();
  loop.tick(Command::pivot_to(6, kPi));
  const auto done = loop.run_until(EventKind::kDone, 6);
  ASSERT_TRUE(done);
  EXPECT_NEAR(std::abs(loop.plant_.yaw_rad()), kPi, ControllerParams{}.pivot_tolerance_rad);
}

TEST(ControlStep, TwistKeepsTurningWhileItsForwardSpeedIsHeld) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::twist(9, 0.2, 0.3, 5.0));
  for (int k = 0; k < 50; ++k) loop.tick();
  fill_scan(*loop.scan_, 0.25);
  const StepOutput out = loop.tick();
  EXPECT_EQ(out.twist.linear_mps, 0.0);
  EXPECT_GT(out.twist.angular_radps, 0.0);
  ASSERT_TRUE(has_event(out, EventKind::kObstacleStop, 9));
  // One notice per onset, not one per period; the twist itself carries on.
  const StepOutput next = loop.tick();
  EXPECT_EQ(next.event_count, 0u);
  EXPECT_EQ(loop.step_.state().active, ActiveController::kTwist);
  // Backing away is allowed while the scan is fresh.
  const StepOutput back = loop.tick(Command::twist(10, -0.1, 0.0, 1.0));
  EXPECT_TRUE(has_event(back, EventKind::kCancelled, 9));
  EXPECT_LT(back.twist.linear_mps, 0.0);
}

TEST(ControlStep, TimedTwistStopsAtItsDeadline) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::twist(11, 0.1, 0.0, 0.5));
  int moving = 1;
  std::optional<Event> done;
  for (int k = 0; k < 100 && !done; ++k) {
    const StepOutput out = loop.tick();
    if (has_event(out, EventKind::kDone, 11)) {
      done = out.events[0];
      EXPECT_EQ(out.twist, hal::Twist{});
    } else {
      ++moving;
    }
  }
  ASSERT_TRUE(done);
  EXPECT_EQ(moving, 50);
  EXPECT_NEAR(done->travelled_m, loop.plant_.x_m(), 1e-9);
}

class ControlStepLatch : public ::testing::TestWithParam<int> {
 protected:
  static hal::SafetyFlags tripped(int which) {
    hal::SafetyFlags f;
    (which == 0 ? f.bumper : which == 1 ? f.cliff : f.wheel_drop) = true;
    return f;
  }
};

TEST_P(ControlStepLatch, SafetySensorStopsEverythingUntilCleared) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::forward(1, 2.0, 0.0));
  for (int k = 0; k < 50; ++k) loop.tick();
  loop.safety_ = tripped(GetParam());
  const std::uint32_t flag = fault_flags_of(loop.safety_);
  StepOutput out = loop.tick();
  EXPECT_EQ(out.twist, hal::Twist{});
  ASSERT_TRUE(has_event(out, EventKind::kFault, 1));
  EXPECT_EQ(out.events[0].flags, flag);
  // Clearing while the sensor still reports is refused.
  out = loop.tick(Command::clear_fault(2));
  EXPECT_TRUE(has_event(out, EventKind::kFault, 2));
  // The sensor releases: still latched, motion refused, no movement.
  loop.safety_ = {};
  for (int k = 0; k < 20; ++k) EXPECT_EQ(loop.tick().twist, hal::Twist{});
  out = loop.tick(Command::pivot_to(3, 1.0));
  EXPECT_TRUE(has_event(out, EventKind::kFault, 3));
  EXPECT_EQ(out.twist, hal::Twist{});
  EXPECT_EQ(loop.step_.state().latched_faults, flag);
  // An explicit clear: motion allowed again.
  out = loop.tick(Command::clear_fault(4));
  EXPECT_TRUE(has_event(out, EventKind::kDone, 4));
  EXPECT_EQ(loop.step_.state().latched_faults, fault::kNone);
  out = loop.tick(Command::pivot_to(5, 1.0));
  EXPECT_NE(out.twist.angular_radps, 0.0);
}

TEST_P(ControlStepLatch, LatchesWhileIdleToo) {
  ControlStepLoop loop;
  loop.tick();
  loop.safety_ = tripped(GetParam());
  const StepOutput out = loop.tick();
  EXPECT_TRUE(has_event(out, EventKind::kFaultLatched, 0));
  loop.safety_ = {};
  EXPECT_TRUE(has_event(loop.tick(Command::twist(1, 0.1, 0.0, 1.0)), EventKind::kFault, 1));
}

INSTANTIATE_TEST_SUITE_P(ControlStepBumperCliffWheelDrop, ControlStepLatch, ::testing::Values(0, 1, 2));

TEST(ControlStep, NonFiniteOdometryGivesZeroTwistAndAFault) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::twist(1, 0.2, 0.5, 5.0));
  for (int k = 0; k < 30; ++k) loop.tick();
  hal::OdometrySample bad = loop.plant_.base_state(loop.now_).odom;
  bad.yaw_rad = std::numeric_limits<double>::quiet_NaN();
  loop.odom_override_ = bad;
  const StepOutput out = loop.tick();
  EXPECT_EQ(out.twist, hal::Twist{});
  EXPECT_TRUE(has_event(out, EventKind::kFault, 1));
  EXPECT_EQ(out.events[0].flags, fault::kOdometryInvalid);
  EXPECT_TRUE(std::isfinite(loop.step_.state().pose.yaw_rad));
  EXPECT_TRUE(has_event(loop.tick(Command::pivot_to(2, 1.0)), EventKind::kFault, 2));
}

TEST(ControlStep, StaleOrMissingOdometryForbidsMotion) {
  ControlStepLoop loop;
  loop.odom_override_ = hal::OdometrySample{};  // stamp 0: none yet
  StepOutput out = loop.tick(Command::pivot_to(1, 1.0));
  EXPECT_TRUE(has_event(out, EventKind::kFault, 1));
  EXPECT_EQ(out.twist, hal::Twist{});
  loop.odom_override_.reset();
  loop.tick(Command::pivot_to(2, 1.0));
  EXPECT_NE(loop.tick().twist.angular_radps, 0.0);
  hal::OdometrySample old = loop.plant_.base_state(loop.now_ - 300'000'000).odom;  // 0.3 s old
  loop.odom_override_ = old;
  out = loop.tick();
  EXPECT_EQ(out.twist, hal::Twist{});
  EXPECT_TRUE(has_event(out, EventKind::kFault, 2));
}

TEST(ControlStep, NonFiniteCommandIsRefused) {
  ControlStepLoop loop;
  loop.tick();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Command bad[] = {Command::pivot_to(1, nan), Command::forward(2, inf, 0.0),
                         Command::forward(3, -0.5, 0.0), Command::twist(4, nan, 0.0, 1.0),
                         Command::twist(5, 0.1, 0.0, 0.0)};
  for (const Command& c : bad) {
    const StepOutput out = loop.tick(c);
    EXPECT_TRUE(has_event(out, EventKind::kFault, c.id)) << c.id;
    EXPECT_EQ(out.events[0].flags, fault::kInvalidCommand) << c.id;
    EXPECT_EQ(out.twist, hal::Twist{});
  }
}

TEST(ControlStep, NewCommandCancelsTheActiveOneAndStopStops) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::pivot_to(1, kPi / 2));
  for (int k = 0; k < 20; ++k) loop.tick();
  StepOutput out = loop.tick(Command::pivot_to(2, -kPi / 2));
  EXPECT_TRUE(has_event(out, EventKind::kCancelled, 1));
  EXPECT_EQ(loop.step_.state().command_id, 2u);
  out = loop.tick(Command::stop(3));
  EXPECT_TRUE(has_event(out, EventKind::kCancelled, 2));
  EXPECT_TRUE(has_event(out, EventKind::kDone, 3));
  EXPECT_EQ(out.twist, hal::Twist{});
  EXPECT_EQ(loop.step_.state().active, ActiveController::kNone);
}

TEST(ControlStep, BlindScanForbidsForwardWithScanInvalid) {
  ControlStepLoop loop;
  loop.tick();
  loop.tick(Command::forward(3, 2.0, 0.0));
  for (int k = 0; k < 50; ++k) EXPECT_GT(loop.tick().twist.linear_mps, 0.0);
  // The LiDAR keeps stamping scans but sees nothing (RPLIDAR: range 0 = no return).
  for (std::uint32_t i = 0; i < loop.scan_->beams; ++i) loop.scan_->ranges_m[i] = 0.0f;
  const StepOutput out = loop.tick();
  EXPECT_EQ(out.twist.linear_mps, 0.0);
  ASSERT_TRUE(has_event(out, EventKind::kBlocked, 3));
  EXPECT_EQ(out.events[0].flags, fault::kScanInvalid);
  EXPECT_EQ(loop.step_.state().forward_verdict, ForwardVerdict::kScanInvalid);
  // No forward starts on it, and a twist's linear speed is held; a pivot still turns.
  EXPECT_TRUE(has_event(loop.tick(Command::forward(4, 1.0, 0.0)), EventKind::kBlocked, 4));
  const StepOutput twist = loop.tick(Command::twist(5, 0.2, 0.3, 1.0));
  EXPECT_EQ(twist.twist.linear_mps, 0.0);
  EXPECT_TRUE(has_event(twist, EventKind::kStaleScan, 5));
  loop.tick(Command::pivot_to(6, kPi / 2));
  EXPECT_GT(loop.tick().twist.angular_radps, 0.0);
}

TEST(ControlStep, StopSignalZeroesTheTwistWithinThePeriodAndRefusesMotion) {
  for (const std::uint32_t signal : {fault::kOperatorStop, fault::kHalt}) {
    for (const bool pivot : {false, true}) {
      ControlStepLoop loop;
      loop.tick();
      loop.tick(pivot ? Command::pivot_to(1, kPi) : Command::forward(1, 2.0, 0.0));
      for (int k = 0; k < 60; ++k) loop.tick();
      const hal::BaseState base = loop.plant_.base_state(loop.now_);
      loop.scan_->stamp_ns = loop.now_;
      const StepOutput out = loop.step_.rt_step(loop.now_, base, loop.scan_.get(), std::nullopt, signal);
      EXPECT_EQ(out.twist, hal::Twist{}) << (pivot ? "pivot" : "forward");
      ASSERT_TRUE(has_event(out, EventKind::kCancelled, 1));
      EXPECT_EQ(out.events[0].flags, signal);
      loop.now_ += kPeriodNs;
      // While it is set, motion commands are refused and nothing moves.
      const StepOutput refused =
          loop.step_.rt_step(loop.now_, loop.plant_.base_state(loop.now_), loop.scan_.get(),
                             Command::forward(2, 1.0, 0.0), signal);
      EXPECT_TRUE(has_event(refused, EventKind::kFault, 2));
      EXPECT_EQ(refused.events[0].flags & signal, signal);
      EXPECT_EQ(refused.twist, hal::Twist{});
      EXPECT_EQ(loop.step_.state().external_stop, signal);
      loop.now_ += kPeriodNs;
      // Cleared: the next command runs.
      loop.tick(Command::forward(3, 1.0, 0.0));
      EXPECT_GT(loop.tick().twist.linear_mps, 0.0);
    }
  }
}

TEST(ControlStep, TwistIsClampedToTheLimitsWhateverTheControllerAsks) {
  ControlStepParams p;
  p.controllers.max_angular_radps = 0.25;  // below the heading hold's 0.3 rad/s correction
  p.controllers.max_heading_correction_radps = 0.3;
  ControlStepLoop loop(p);
  loop.tick();
  loop.tick(Command::forward(1, 1.0, 0.5));  // half a radian off: the heading hold saturates
  double max_w = 0.0, max_v = 0.0;
  for (int k = 0; k < 100; ++k) {
    const StepOutput out = loop.tick();
    max_w = std::max(max_w, std::abs(out.twist.angular_radps));
    max_v = std::max(max_v, std::abs(out.twist.linear_mps));
  }
  EXPECT_LE(max_w, 0.25);
  EXPECT_GT(max_w, 0.2);  // it did turn, at the limit
  EXPECT_LE(max_v, p.controllers.max_linear_mps);
  // A twist asking for more than the limits gets the limits.
  loop.tick(Command::twist(2, 5.0, -10.0, 2.0));
  for (int k = 0; k < 100; ++k) {
    const StepOutput out = loop.tick();
    EXPECT_LE(out.twist.linear_mps, p.controllers.max_linear_mps);
    EXPECT_GE(out.twist.angular_radps, -0.25);
  }
}

TEST(ControlStep, AReversalDeceleratesAtTheRampAStopIsImmediate) {
  ControlStepLoop loop;
  const ControllerParams& c = loop.step_.params().controllers;
  loop.tick();
  loop.tick(Command::twist(1, 0.3, 0.0, 5.0));
  double v = 0.0;
  for (int k = 0; k < 100; ++k) v = loop.tick().twist.linear_mps;
  ASSERT_NEAR(v, 0.3, 1e-9);
  // Backwards at once: the output slows at the acceleration limit, through zero, then backs up.
  loop.tick(Command::twist(2, -0.3, 0.0, 5.0));  // this period already obeys the limit
  double previous = 0.3 - c.linear_accel_mps2 * kPeriodS;
  bool crossed = false;
  for (int k = 0; k < 200; ++k) {
    const double now = loop.tick().twist.linear_mps;
    if (previous > 0.0) {
      EXPECT_GE(now, previous - c.linear_accel_mps2 * kPeriodS - 1e-12);
    }
    crossed = crossed || now < 0.0;
    previous = now;
  }
  EXPECT_TRUE(crossed);
  EXPECT_NEAR(previous, -0.3, 1e-9);
  // A stop is not ramped.
  EXPECT_EQ(loop.tick(Command::stop(3)).twist, hal::Twist{});
}

TEST(ControlStep, NoAllocationAcross10000Steps) {
  ControlStepLoop loop;
  loop.tick();
  // Only rt_step is counted: the plant's delay line (a deque) allocates as it goes.
  auto scan = std::make_unique<hal::ScanSample>();
  fill_scan(*scan, 0.0);
  hal::BaseState base;
  const Command script[] = {Command::pivot_to(1, kPi / 2), Command::forward(2, 0.5, kPi / 2),
                            Command::twist(3, 0.1, 0.2, 0.5), Command::stop(4),
                            Command::reset_odometry_frame(5), Command::clear_fault(6)};
  hal::TimeNs now = loop.now_;
  testing::UnicyclePlant plant;
  std::size_t events = 0;
  std::size_t allocations = 0;
  for (int k = 0; k < 10'000; ++k) {
    base = plant.base_state(now);
    base.safety.bumper = (k % 2500) > 2400;  // latch and clear now and then
    scan->stamp_ns = (k % 1000) < 900 ? now : scan->stamp_ns;  // stale now and then
    std::optional<Command> cmd;
    if (k % 300 == 0) cmd = script[(k / 300) % 6];
    const hal::ScanSample* latest = (k % 3000) < 2900 ? scan.get() : nullptr;
    const std::size_t before = testing::g_allocations_on_this_thread;
    const StepOutput out = loop.step_.rt_step(now, base, latest, cmd);
    allocations += testing::g_allocations_on_this_thread - before;
    events += out.event_count;
    plant.step(out.twist, kPeriodS);
    now += kPeriodNs;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(events, 20u);  // the script did exercise commands and stops
}

}  // namespace
}  // namespace cmn::rt
