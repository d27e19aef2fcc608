// Forward controller on the unicycle plant (seed §2.6.1.2, with heading hold).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "estimators/pose.hpp"
#include "rt/controllers/forward.hpp"
#include "tests/rt/unicycle_plant.hpp"

namespace cmn::rt {
namespace {

constexpr double kDt = 0.01;
constexpr hal::TimeNs kDtNs = 10'000'000;

struct ForwardRun {
  std::vector<double> linear_mps;
  MotionStatus status = MotionStatus::kRunning;
  double travelled_m = 0.0;
  double seconds = 0.0;
  testing::UnicyclePlant plant;
};

ForwardRun run_forward(const ControllerParams& params, double distance_m, double yaw_rad,
                       testing::UnicyclePlantParams plant_params = {}) {
  ForwardController forward(params);
  ForwardRun run{{}, MotionStatus::kRunning, 0.0, 0.0,
                 testing::UnicyclePlant(plant_params, 1.0, 2.0, yaw_rad)};
  hal::TimeNs now = 5'000'000'000;
  const auto pose = [&run] {
    return PlanarPose{run.plant.x_m(), run.plant.y_m(), wrap_angle_rad(run.plant.yaw_rad())};
  };
  forward.start(now, pose(), distance_m, yaw_rad);
  for (int k = 0; k < 100'000; ++k) {
    const ForwardOutput out = forward.rt_update(now, pose(), kDt);
    run.linear_mps.push_back(out.linear_mps);
    if (out.status != MotionStatus::kRunning) {
      run.status = out.status;
      break;
    }
    run.plant.step({out.linear_mps, out.angular_radps}, kDt);
    now += kDtNs;
  }
  run.travelled_m = forward.travelled_m();
  run.seconds = static_cast<double>(run.linear_mps.size()) * kDt;
  return run;
}

TEST(ControllerForward, ReachesTheDistanceWithinToleranceAndReportsIt) {
  const ControllerParams p;
  const ForwardRun run = run_forward(p, 0.43, 0.0);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_NEAR(run.travelled_m, 0.43, p.forward_tolerance_m);
  EXPECT_NEAR(run.plant.x_m() - 1.0, run.travelled_m, 1e-9);
  EXPECT_NEAR(run.plant.y_m(), 2.0, 1e-9);
  double peak = 0.0;
  for (double v : run.linear_mps) peak = std::max(peak, v);
  EXPECT_LE(peak, p.max_linear_mps);
  EXPECT_GT(peak, 0.9 * p.max_linear_mps);  // it does ramp up, not crawl at min speed
}

TEST(ControllerForward, RampsUpAndDownWithinTheAccelerationLimit) {
  const ControllerParams p;
  const ForwardRun run = run_forward(p, 1.0, 0.0);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  const double step = p.linear_accel_mps2 * kDt + 1e-12;
  for (std::size_t k = 1; k + 1 < run.linear_mps.size(); ++k) {
    EXPECT_GE(run.linear_mps[k], p.min_linear_mps - 1e-12);
    EXPECT_LE(std::abs(run.linear_mps[k] - run.linear_mps[k - 1]), step) << k;
  }
  // Slow near the end: the last moving command is close to min speed.
  EXPECT_LT(run.linear_mps[run.linear_mps.size() - 2], 0.1 * p.max_linear_mps + p.min_linear_mps);
}

TEST(ControllerForward, TravelledIsTheProjectionOnTheTargetHeading) {
  const ControllerParams p;
  const ForwardRun run = run_forward(p, 0.5, std::numbers::pi / 2);  // north: +y
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_NEAR(run.plant.y_m() - 2.0, run.travelled_m, 1e-6);
  EXPECT_NEAR(run.travelled_m, 0.5, p.forward_tolerance_m);
  EXPECT_NEAR(run.plant.x_m(), 1.0, 1e-3);
}

// A caster dragging the robot to the left: the heading hold keeps it on the axis; with the gain
// at zero it drifts off by far more.
TEST(ControllerForward, HoldsHeadingAgainstADisturbance) {
  testing::UnicyclePlantParams drag;
  drag.angular_disturbance_radps = 0.1;
  const ControllerParams held;
  ControllerParams unheld;
  unheld.heading_gain_radps_per_rad = 0.0;
  const ForwardRun a = run_forward(held, 1.0, 0.0, drag);
  const ForwardRun b = run_forward(unheld, 1.0, 0.0, drag);
  ASSERT_EQ(a.status, MotionStatus::kDone);
  ASSERT_EQ(b.status, MotionStatus::kDone);
  // Proportional hold: the steady error is disturbance / gain = 0.05 rad.
  EXPECT_LT(std::abs(wrap_angle_rad(a.plant.yaw_rad())), 0.06);
  EXPECT_GT(std::abs(wrap_angle_rad(b.plant.yaw_rad())), 3.0 * std::abs(wrap_angle_rad(a.plant.yaw_rad())));
  EXPECT_LT(std::abs(a.plant.y_m() - 2.0), std::abs(b.plant.y_m() - 2.0));
  EXPECT_NEAR(a.travelled_m, 1.0, held.forward_tolerance_m);
}

TEST(ControllerForward, WheelSlipStillEndsOnTheOdometryDistance) {
  const ControllerParams p;
  testing::UnicyclePlantParams slip;
  slip.linear_scale = 0.7;
  const ForwardRun run = run_forward(p, 0.43, 0.0, slip);
  ASSERT_EQ(run.status, MotionStatus::kDone);
  EXPECT_NEAR(run.travelled_m, 0.43, p.forward_tolerance_m);
}

TEST(ControllerForward, StuckRobotTimesOut) {
  ControllerParams p;
  p.forward_timeout_margin_s = 0.5;
  testing::UnicyclePlantParams stuck;
  stuck.linear_scale = 0.0;
  const ForwardRun run = run_forward(p, 0.2, 0.0, stuck);
  EXPECT_EQ(run.status, MotionStatus::kTimeout);
  EXPECT_DOUBLE_EQ(run.linear_mps.back(), 0.0);
  EXPECT_NEAR(run.seconds, 0.2 / p.min_linear_mps + 0.5, 2 * kDt);
  EXPECT_NEAR(run.travelled_m, 0.0, 1e-12);
}

TEST(ControllerForward, ZeroDistanceIsDoneAtOnce) {
  const ControllerParams p;
  const ForwardRun run = run_forward(p, 0.0, 0.0);
  EXPECT_EQ(run.status, MotionStatus::kDone);
  EXPECT_EQ(run.linear_mps.size(), 1u);
  EXPECT_DOUBLE_EQ(run.linear_mps.front(), 0.0);
}

}  // namespace
}  // namespace cmn::rt
