// Pivot controller step responses on the unicycle plant (seed §2.6.1.1, with the thesis's
// asymmetric right-turn speed fixed).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "estimators/pose.hpp"
#include "rt/controllers/pivot.hpp"
#include "tests/rt/unicycle_plant.hpp"

namespace cmn::rt {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDt = 0.01;
constexpr hal::TimeNs kDtNs = 10'000'000;

struct PivotRun {
  std::vector<double> commands_radps;
  MotionStatus status = MotionStatus::kRunning;
  double final_yaw_rad = 0.0;      // unwrapped plant yaw
  std::uint32_t overturns = 0;
  double seconds = 0.0;
};

PivotRun run_pivot(const ControllerParams& params, double start_yaw, double target_yaw,
                   testing::UnicyclePlantParams plant_params = {}, double max_s = 60.0) {
  PivotController pivot(params);
  testing::UnicyclePlant plant(plant_params, 0.0, 0.0, start_yaw);
  hal::TimeNs now = 1'000'000'000;
  pivot.start(now, wrap_angle_rad(start_yaw), target_yaw);
  PivotRun run;
  for (int k = 0; k < static_cast<int>(max_s / kDt); ++k) {
    const PivotOutput out = pivot.rt_update(now, wrap_angle_rad(plant.yaw_rad()), kDt);
    run.commands_radps.push_back(out.angular_radps);
    if (out.status != MotionStatus::kRunning) {
      run.status = out.status;
      break;
    }
    plant.step({0.0, out.angular_radps}, kDt);
    now += kDtNs;
  }
  run.final_yaw_rad = plant.yaw_rad();
  run.overturns = pivot.overturns();
  run.seconds = static_cast<double>(run.commands_radps.size()) * kDt;
  return run;
}

double max_abs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

TEST(ControllerPivot, LeftQuarterTurnSettlesWithinToleranceUnderMaxSpeed) {
  const ControllerParams p;
  const PivotRun run = run_pivot(p, 0.0, kPi / 2);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_LE(std::abs(run.final_yaw_rad - kPi / 2), p.pivot_tolerance_rad);
  EXPECT_GT(run.commands_radps.front(), 0.0);
  EXPECT_LE(max_abs(run.commands_radps), p.max_angular_radps);
  EXPECT_DOUBLE_EQ(run.commands_radps.back(), 0.0);
  EXPECT_EQ(run.overturns, 0u);
}

TEST(ControllerPivot, RightQuarterTurnSettlesWithinTolerance) {
  const ControllerParams p;
  const PivotRun run = run_pivot(p, 0.0, -kPi / 2);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_LE(std::abs(run.final_yaw_rad + kPi / 2), p.pivot_tolerance_rad);
  EXPECT_LT(run.commands_radps.front(), 0.0);
  EXPECT_LE(max_abs(run.commands_radps), p.max_angular_radps);
}

// The thesis ran right turns at min speed (it tested the signed angle): here a right turn is the
// mirror of the left one, tick for tick (up to rounding in the angle wrap), with the same top
// speed.
TEST(ControllerPivot, RightTurnIsTheMirrorImageOfTheLeftTurn) {
  const ControllerParams p;
  for (const double angle : {kPi / 2, kPi / 4, 0.1, 3.0}) {
    const PivotRun left = run_pivot(p, 0.2, 0.2 + angle);
    const PivotRun right = run_pivot(p, -0.2, -0.2 - angle);
    ASSERT_EQ(left.commands_radps.size(), right.commands_radps.size()) << angle;
    for (std::size_t k = 0; k < left.commands_radps.size(); ++k) {
      EXPECT_NEAR(left.commands_radps[k], -right.commands_radps[k], 1e-9) << angle << " tick " << k;
    }
  }
  const PivotRun right = run_pivot(p, 0.0, -kPi / 2);
  EXPECT_DOUBLE_EQ(max_abs(right.commands_radps), p.max_angular_radps);
}

TEST(ControllerPivot, TurnsTheShortWayThroughPi) {
  const ControllerParams p;
  // From 3.0 rad to -3.0 rad is 0.283 rad to the left through pi, not 6.0 rad to the right.
  const PivotRun run = run_pivot(p, 3.0, -3.0);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_GT(run.commands_radps.front(), 0.0);
  EXPECT_NEAR(run.final_yaw_rad, 2.0 * kPi - 3.0, p.pivot_tolerance_rad);
  // And the mirror: from -3.0 to 3.0 goes right.
  const PivotRun back = run_pivot(p, -3.0, 3.0);
  ASSERT_EQ(back.status, MotionStatus::kDone);
  EXPECT_NEAR(back.final_yaw_rad, -(2.0 * kPi - 3.0), p.pivot_tolerance_rad);
}

TEST(ControllerPivot, HalfTurnReachesTheOppositeYaw) {
  const ControllerParams p;
  const PivotRun run = run_pivot(p, 0.0, kPi);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_LE(std::abs(wrap_angle_rad(run.final_yaw_rad - kPi)), p.pivot_tolerance_rad);
  EXPECT_NEAR(std::abs(run.final_yaw_rad), kPi, p.pivot_tolerance_rad);  // one way, no wobble
}

TEST(ControllerPivot, SpeedRampsWithinTheAccelerationLimitBetweenMinAndMax) {
  const ControllerParams p;
  const PivotRun run = run_pivot(p, 0.0, kPi / 2);
  const double step = p.angular_accel_radps2 * kDt + 1e-12;
  for (std::size_t k = 1; k + 1 < run.commands_radps.size(); ++k) {
    const double w = run.commands_radps[k], w0 = run.commands_radps[k - 1];
    if (w == 0.0) continue;  // inside the tolerance: stopped
    EXPECT_GE(w, p.min_angular_radps - 1e-12) << k;
    EXPECT_LE(std::abs(w - w0), step) << k;
  }
  // It does reach full speed on a quarter turn (the ramp is not just min speed).
  EXPECT_DOUBLE_EQ(max_abs(run.commands_radps), p.max_angular_radps);
}

TEST(ControllerPivot, SettlesOnlyAfterStayingInsideTheTolerance) {
  ControllerParams p;
  p.pivot_settle_s = 0.2;
  const PivotRun run = run_pivot(p, 0.0, 0.002);  // already inside the tolerance
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_EQ(max_abs(run.commands_radps), 0.0);
  EXPECT_NEAR(run.seconds, 0.2, 1.5 * kDt);
}

// A plant that slides on when it stops: the pivot passes the target, halts, and turns back at
// min speed (the thesis halted and kept the error).
TEST(ControllerPivot, OverturnTurnsBackAtMinSpeedAndIsCounted) {
  const ControllerParams p;
  testing::UnicyclePlantParams plant;
  plant.coast_once_rad = 0.05;  // ~3 degrees past the stop
  const PivotRun run = run_pivot(p, 0.0, kPi / 2, plant);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_EQ(run.overturns, 1u);
  EXPECT_LE(std::abs(run.final_yaw_rad - kPi / 2), p.pivot_tolerance_rad);
  // After the pass every moving command is a right turn at min speed.
  bool turned_back = false;
  for (double w : run.commands_radps) {
    if (w < 0.0) {
      turned_back = true;
      EXPECT_DOUBLE_EQ(w, -p.min_angular_radps);
    }
  }
  EXPECT_TRUE(turned_back);
}

// A plant whose actuator lags so much that min speed always coasts past the tolerance band: the
// pivot turns back and forth a bounded number of times and then gives up instead of spinning on.
TEST(ControllerPivot, PersistentOverturnGivesUpAfterMaxOverturns) {
  ControllerParams p;
  p.max_overturns = 2;
  testing::UnicyclePlantParams plant;
  plant.delay_ticks = 15;  // 0.15 s at 0.2 rad/s = 1.7 degrees of coast
  const PivotRun run = run_pivot(p, 0.0, kPi / 2, plant);
  EXPECT_EQ(run.status, MotionStatus::kTimeout);
  EXPECT_EQ(run.overturns, 3u);
  EXPECT_LT(std::abs(run.final_yaw_rad - kPi / 2), 0.1);  // it never ran far past
}

TEST(ControllerPivot, StalledWheelsTimeOut) {
  ControllerParams p;
  p.pivot_timeout_margin_s = 1.0;
  testing::UnicyclePlantParams plant;
  plant.angular_scale = 0.0;
  const PivotRun run = run_pivot(p, 0.0, kPi / 2, plant);
  EXPECT_EQ(run.status, MotionStatus::kTimeout);
  EXPECT_DOUBLE_EQ(run.commands_radps.back(), 0.0);
  // Budget: |error| / min speed + margin.
  EXPECT_NEAR(run.seconds, (kPi / 2) / p.min_angular_radps + 1.0, 2 * kDt);
}

TEST(ControllerPivot, AbsoluteTargetCorrectsAStartingError) {
  const ControllerParams p;
  // Facing east but 4 degrees off: a pivot to north ends at north, not at 90 + 4 degrees.
  const PivotRun run = run_pivot(p, 0.07, kPi / 2);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_LE(std::abs(run.final_yaw_rad - kPi / 2), p.pivot_tolerance_rad);
}

}  // namespace
}  // namespace cmn::rt
