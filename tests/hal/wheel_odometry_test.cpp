// WheelOdometry: integrates the simulated wheel motion with its own errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "hal/sim/wheel_odometry.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn {
namespace {

constexpr double kRes = 0.05;
constexpr double kPi = std::numbers::pi;

WorldMap room() {
  WorldMap w;
  w.meta.resolution_m = kRes;
  w.meta.origin = Eigen::Vector3d(-kRes, -kRes, 0.0);
  w.width = 122;
  w.height = 82;  // 6 m x 4 m free inside a one-pixel wall
  w.cells.assign(static_cast<std::size_t>(w.width * w.height), Cell::kOccupied);
  for (int row = 1; row < w.height - 1; ++row) {
    for (int col = 1; col < w.width - 1; ++col) {
      w.cells[static_cast<std::size_t>(row * w.width + col)] = Cell::kFree;
    }
  }
  return w;
}

OdometryNoiseParams exact() { return {0.0, 0.0, 0.0}; }

double sigma_of(const std::vector<double>& v) {
  double sum = 0.0, sum2 = 0.0;
  for (const double x : v) sum += x;
  const double mean = sum / static_cast<double>(v.size());
  for (const double x : v) sum2 += (x - mean) * (x - mean);
  return std::sqrt(sum2 / static_cast<double>(v.size() - 1));
}

// A wiggly drive with the default (noisy) physics: the wheel motion is not the command, and
// exact odometry must still follow the truth, because it integrates what the wheels did.
TEST(WorldSimOdometry, WithoutNoiseItIsTheTruthsMotion) {
  WorldSim sim(room(), SimParams{}, 5);
  const Pose2 start(2.0, 2.0, 0.7);
  sim.set_pose(start);
  WheelOdometry odom(exact(), 1);
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 0.005;
    const MoveResult m = sim.drive(0.3 * std::cos(0.5 * t), 1.2 * std::sin(0.8 * t), 0.005);
    ASSERT_FALSE(m.collided);
    odom.integrate(m, 0.005);
  }
  const Pose2 truth = start.between(sim.pose());
  ASSERT_GT(truth.position_m.norm(), 0.2);
  EXPECT_NEAR(odom.pose().x(), truth.x(), 1e-9);
  EXPECT_NEAR(odom.pose().y(), truth.y(), 1e-9);
  EXPECT_NEAR(wrap_angle_rad(odom.pose().yaw_rad - truth.yaw_rad), 0.0, 1e-9);
}

TEST(WorldSimOdometry, StartsAndResetsAtTheZeroPoseWithVelocities) {
  WheelOdometry odom(exact(), 1);
  EXPECT_EQ(odom.pose().x(), 0.0);
  odom.integrate({0.01, false, 0.02}, 0.01);
  EXPECT_NEAR(odom.linear_mps(), 1.0, 1e-12);
  EXPECT_NEAR(odom.angular_radps(), 2.0, 1e-12);
  EXPECT_GT(odom.pose().x(), 0.0);
  odom.reset();
  EXPECT_EQ(odom.pose().x(), 0.0);
  EXPECT_EQ(odom.pose().yaw_rad, 0.0);
  EXPECT_EQ(odom.linear_mps(), 0.0);
}

TEST(WorldSimOdometry, DistanceScaleErrorHasTheGivenSigma) {
  std::vector<double> error;
  for (std::uint64_t seed = 1; seed <= 2000; ++seed) {
    WheelOdometry odom({0.02, 0.0, 0.0}, seed);
    for (int k = 0; k < 100; ++k) odom.integrate({0.01, false, 0.0}, 0.01);  // 1 m
    error.push_back(odom.pose().x() - 1.0);
    EXPECT_NEAR(odom.pose().x(), odom.distance_scale(), 1e-12);
  }
  EXPECT_NEAR(sigma_of(error), 0.02, 0.02 * 0.05);
}

TEST(WorldSimOdometry, YawDriftGrowsWithTheSquareRootOfTheAngleTurned) {
  std::vector<double> error;
  WheelOdometry odom({0.0, 0.03, 0.0}, 9);
  for (int trial = 0; trial < 2000; ++trial) {
    odom.reset();
    for (int k = 0; k < 200; ++k) odom.integrate({0.0, false, 4.0 * kPi / 200.0}, 0.01);
    error.push_back(wrap_angle_rad(odom.pose().yaw_rad));  // two full turns: truth is 0
  }
  EXPECT_NEAR(sigma_of(error), 0.03 * std::sqrt(4.0 * kPi), 0.03 * std::sqrt(4.0 * kPi) * 0.05);
}

TEST(WorldSimOdometry, YawDriftsPerMetreDriven) {
  std::vector<double> error;
  WheelOdometry odom({0.0, 0.0, 0.02}, 10);
  for (int trial = 0; trial < 2000; ++trial) {
    odom.reset();
    for (int k = 0; k < 400; ++k) odom.integrate({0.01, false, 0.0}, 0.01);  // 4 m
    error.push_back(odom.pose().yaw_rad);
  }
  EXPECT_NEAR(sigma_of(error), 0.02 * 2.0, 0.02 * 2.0 * 0.05);
}

// With noise, the odometry of a real drive wanders off the truth by about the configured error.
TEST(WorldSimOdometry, DriftsFromTheTruthWithNoise) {
  std::vector<double> along;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    WorldSim sim(room(), SimParams{}, seed);
    sim.set_pose(Pose2(1.0, 2.0, 0.0));
    WheelOdometry odom({0.03, 0.0, 0.0}, seed);
    for (int k = 0; k < 400; ++k) odom.integrate(sim.drive(0.5, 0.0, 0.005), 0.005);
    const Pose2 truth = Pose2(1.0, 2.0, 0.0).between(sim.pose());
    along.push_back(odom.pose().x() / truth.x() - 1.0);
  }
  EXPECT_NEAR(sigma_of(along), 0.03, 0.03 * 0.15);
}

TEST(WorldSimOdometry, DeterministicPerSeed) {
  const OdometryNoiseParams p;
  WheelOdometry a(p, 3), b(p, 3), c(p, 4);
  for (int k = 0; k < 100; ++k) {
    for (WheelOdometry* o : {&a, &b, &c}) o->integrate({0.01, false, 0.01}, 0.01);
  }
  EXPECT_EQ(a.pose().x(), b.pose().x());
  EXPECT_EQ(a.pose().yaw_rad, b.pose().yaw_rad);
  EXPECT_NE(a.pose().x(), c.pose().x());
}

TEST(WorldSimOdometry, BadParamsThrowNamingTheKey) {
  EXPECT_THROW(WheelOdometry({-0.1, 0.0, 0.0}, 1), std::invalid_argument);
  try {
    WheelOdometry odom({0.0, std::nan(""), 0.0}, 1);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("odometry.yaw_drift_sigma_rad_per_rad"));
  }
}

}  // namespace
}  // namespace cmn
