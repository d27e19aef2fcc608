// Timed twist: held until its deadline, then zero.

#include <gtest/gtest.h>

#include "rt/controllers/timed_twist.hpp"

namespace cmn::rt {
namespace {

constexpr hal::TimeNs kDtNs = 10'000'000;

TEST(ControllerTimedTwist, HoldsTheTwistAndStopsAtTheDeadline) {
  const ControllerParams p;
  TimedTwistController twist(p);
  const hal::TimeNs t0 = 1'000'000'000;
  twist.start(t0, 0.2, -0.5, 1.0, hal::Twist{0.2, -0.5});  // already moving: no ramp
  hal::TimeNs now = t0;
  int running = 0;
  for (; running < 1000; ++running, now += kDtNs) {
    const TwistOutput out = twist.rt_update(now, 0.01);
    if (out.status != MotionStatus::kRunning) {
      EXPECT_EQ(out.status, MotionStatus::kDone);
      EXPECT_EQ(out.twist, hal::Twist{});
      break;
    }
    EXPECT_EQ(out.twist, (hal::Twist{0.2, -0.5}));
  }
  EXPECT_EQ(running, 100);  // [t0, t0 + 1 s) in 10 ms periods
  EXPECT_EQ(now, t0 + 1'000'000'000);
  // And stays stopped.
  EXPECT_EQ(twist.rt_update(now + kDtNs, 0.01).twist, hal::Twist{});
}

TEST(ControllerTimedTwist, RampsFromRestAndClampsToTheLimits) {
  const ControllerParams p;
  TimedTwistController twist(p);
  twist.start(0, 5.0, -9.0, 10.0);
  EXPECT_DOUBLE_EQ(twist.goal().linear_mps, p.max_linear_mps);
  EXPECT_DOUBLE_EQ(twist.goal().angular_radps, -p.max_angular_radps);
  const TwistOutput first = twist.rt_update(0, 0.01);
  EXPECT_DOUBLE_EQ(first.twist.linear_mps, p.linear_accel_mps2 * 0.01);
  EXPECT_DOUBLE_EQ(first.twist.angular_radps, -p.angular_accel_radps2 * 0.01);
  TwistOutput out;
  for (int k = 1; k < 200; ++k) out = twist.rt_update(k * kDtNs, 0.01);
  EXPECT_DOUBLE_EQ(out.twist.linear_mps, p.max_linear_mps);
  EXPECT_DOUBLE_EQ(out.twist.angular_radps, -p.max_angular_radps);
}

TEST(ControllerTimedTwist, RampContinuesFromWhatWasActuallySent) {
  const ControllerParams p;
  TimedTwistController twist(p);
  twist.start(0, 0.3, 0.0, 10.0, hal::Twist{0.3, 0.0});
  twist.rt_note_sent(hal::Twist{0.0, 0.0});  // the obstacle stop held linear at zero
  const TwistOutput out = twist.rt_update(kDtNs, 0.01);
  EXPECT_DOUBLE_EQ(out.twist.linear_mps, p.linear_accel_mps2 * 0.01);
}

}  // namespace
}  // namespace cmn::rt
