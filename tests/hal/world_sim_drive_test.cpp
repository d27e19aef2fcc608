// WorldSim::drive: continuous unicycle physics with lag, limits, noise, slip and collisions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "hal/sim/world_sim.hpp"

namespace cmn {
namespace {

constexpr double kRes = 0.05;
constexpr double kPi = std::numbers::pi;

// A free room of w x h metres spanning world [0, w] x [0, h], walled by one occupied pixel.
WorldMap room(double w_m = 6.0, double h_m = 3.0) {
  WorldMap w;
  w.meta.resolution_m = kRes;
  w.meta.origin = Eigen::Vector3d(-kRes, -kRes, 0.0);
  w.width = static_cast<int>(std::lround(w_m / kRes)) + 2;
  w.height = static_cast<int>(std::lround(h_m / kRes)) + 2;
  w.cells.assign(static_cast<std::size_t>(w.width * w.height), Cell::kOccupied);
  for (int row = 1; row < w.height - 1; ++row) {
    for (int col = 1; col < w.width - 1; ++col) {
      w.cells[static_cast<std::size_t>(row * w.width + col)] = Cell::kFree;
    }
  }
  return w;
}

// The room with a wall one pixel thick across it at world x in [x_m, x_m + 1 px].
WorldMap room_with_thin_wall(double x_m) {
  WorldMap w = room();
  const int col = static_cast<int>(std::lround(x_m / kRes)) + 1;
  for (int row = 0; row < w.height; ++row) {
    w.cells[static_cast<std::size_t>(row * w.width + col)] = Cell::kOccupied;
  }
  return w;
}

PhysicsParams ideal_physics() {
  PhysicsParams p;
  p.wheel_lag_s = 0.0;
  p.step_fraction_sigma = 0.0;
  p.step_turn_fraction_sigma = 0.0;
  p.linear_slip_sigma = 0.0;
  p.angular_slip_sigma = 0.0;
  p.yaw_drift_sigma_rad_per_m = 0.0;
  return p;
}

SimParams with_physics(const PhysicsParams& physics) {
  SimParams p;
  p.physics = physics;
  return p;
}

struct Stats {
  double mean = 0.0;
  double sigma = 0.0;
};
Stats stats_of(const std::vector<double>& v) {
  double sum = 0.0, sum2 = 0.0;
  for (const double x : v) sum += x;
  const double mean = sum / static_cast<double>(v.size());
  for (const double x : v) sum2 += (x - mean) * (x - mean);
  return {mean, std::sqrt(sum2 / static_cast<double>(v.size() - 1))};
}

TEST(WorldSimDrive, StraightLineKeepsTheHeadingAndCoversSpeedTimesTime) {
  WorldSim sim(room(), with_physics(ideal_physics()), 1);
  sim.set_pose(Pose2(1.0, 1.0, kPi / 6.0));
  double travelled = 0.0;
  for (int k = 0; k < 100; ++k) {
    const MoveResult m = sim.drive(0.5, 0.0, 0.01);
    ASSERT_FALSE(m.collided);
    travelled += m.distance_m;
    EXPECT_EQ(m.turned_rad, 0.0);
  }
  EXPECT_NEAR(travelled, 0.5, 1e-12);
  EXPECT_NEAR(sim.pose().x(), 1.0 + 0.5 * std::cos(kPi / 6.0), 1e-9);
  EXPECT_NEAR(sim.pose().y(), 1.0 + 0.5 * std::sin(kPi / 6.0), 1e-9);
  EXPECT_DOUBLE_EQ(sim.pose().yaw_rad, kPi / 6.0);
  sim.drive(-0.5, 0.0, 1.0);  // backwards
  EXPECT_NEAR(sim.pose().x(), 1.0, 1e-9);
  EXPECT_NEAR(sim.pose().y(), 1.0, 1e-9);
}

TEST(WorldSimDrive, PureRotationTurnsInPlace) {
  WorldSim sim(room(), with_physics(ideal_physics()), 1);
  sim.set_pose(Pose2(2.0, 1.5, 0.0));
  for (int k = 0; k < 100; ++k) sim.drive(0.0, kPi / 2.0, 0.01);  // a quarter turn in 1 s
  EXPECT_NEAR(sim.pose().yaw_rad, kPi / 2.0, 1e-12);
  EXPECT_EQ(sim.pose().x(), 2.0);
  EXPECT_EQ(sim.pose().y(), 1.5);
  for (int k = 0; k < 100; ++k) sim.drive(0.0, -kPi / 2.0, 0.01);
  EXPECT_NEAR(sim.pose().yaw_rad, 0.0, 1e-12);
}

TEST(WorldSimDrive, ConstantTwistFollowsTheCircle) {
  WorldSim sim(room(), with_physics(ideal_physics()), 1);
  sim.set_pose(Pose2(2.0, 0.5, 0.0));
  // v = 0.5 m/s, w = 0.5 rad/s: a circle of radius 1 m centred on (2, 1.5);
  // 2 pi seconds is a half circle, to (2, 2.5) facing west. Large steps: each follows the exact
  // arc.
  for (int k = 0; k < 20; ++k) sim.drive(0.5, 0.5, kPi / 10.0);
  EXPECT_NEAR(sim.pose().x(), 2.0, 1e-9);
  EXPECT_NEAR(sim.pose().y(), 2.5, 1e-9);
  EXPECT_NEAR(std::abs(sim.pose().yaw_rad), kPi, 1e-9);
}

TEST(WorldSimDrive, WheelsObeyTheLimitsAndTheLag) {
  PhysicsParams physics = ideal_physics();
  physics.max_linear_mps = 0.5;
  physics.max_angular_radps = 1.0;
  WorldSim fast(room(), with_physics(physics), 1);
  fast.set_pose(Pose2(1.0, 1.5, 0.0));
  const MoveResult m = fast.drive(5.0, -9.0, 0.1);
  EXPECT_NEAR(m.distance_m, 0.05, 1e-12);
  EXPECT_NEAR(m.turned_rad, -0.1, 1e-12);
  EXPECT_EQ(fast.wheel_speeds().linear_mps, 0.5);
  EXPECT_EQ(fast.wheel_speeds().angular_radps, -1.0);

  physics.wheel_lag_s = 0.2;
  WorldSim lagging(room(), with_physics(physics), 1);
  lagging.set_pose(Pose2(1.0, 1.5, 0.0));
  for (int k = 0; k < 40; ++k) lagging.drive(0.4, 0.0, 0.005);  // one time constant
  EXPECT_NEAR(lagging.wheel_speeds().linear_mps, 0.4 * (1.0 - std::exp(-1.0)), 1e-9);
  const double x_after_1tau = lagging.pose().x();
  // Distance of a first-order step response after one time constant: v (t - tau (1 - e^-1)).
  EXPECT_NEAR(x_after_1tau - 1.0, 0.4 * (0.2 - 0.2 * (1.0 - std::exp(-1.0))), 0.4 * 0.005);
  for (int k = 0; k < 40; ++k) lagging.drive(0.0, 0.0, 0.005);  // coasting down, not jumping
  EXPECT_GT(lagging.pose().x(), x_after_1tau);
  EXPECT_NEAR(lagging.wheel_speeds().linear_mps, 0.4 * (1.0 - std::exp(-1.0)) * std::exp(-1.0),
              1e-9);
}

TEST(WorldSimDrive, NonFiniteInputsDoNotMove) {
  WorldSim sim(room(), with_physics(ideal_physics()), 1);
  sim.set_pose(Pose2(1.0, 1.5, 0.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(sim.drive(nan, nan, 0.1).distance_m, 0.0);  // a non-finite command is zero
  EXPECT_EQ(sim.drive(0.5, 0.5, nan).distance_m, 0.0);
  EXPECT_EQ(sim.drive(0.5, 0.5, -1.0).distance_m, 0.0);
  EXPECT_EQ(sim.pose().x(), 1.0);
  EXPECT_EQ(sim.pose().yaw_rad, 0.0);
}

TEST(WorldSimDrive, PerStepScaleErrorHasTheGivenSigma) {
  PhysicsParams physics = ideal_physics();
  physics.step_fraction_sigma = 0.04;
  physics.step_turn_fraction_sigma = 0.02;
  WorldSim sim(room(), with_physics(physics), 3);
  sim.set_pose(Pose2(3.0, 1.5, 0.0));
  std::vector<double> linear, angular;
  for (int k = 0; k < 4000; ++k) {
    const double v = (k % 2 == 0) ? 0.2 : -0.2;  // back and forth: stays in the room
    const MoveResult m = sim.drive(v, 1.0, 0.01);
    ASSERT_FALSE(m.collided);
    linear.push_back(m.distance_m / (v * 0.01) - 1.0);
    angular.push_back(m.turned_rad / 0.01 - 1.0);
  }
  const Stats l = stats_of(linear), a = stats_of(angular);
  EXPECT_NEAR(l.mean, 0.0, 4.0 * 0.04 / std::sqrt(4000.0));
  EXPECT_NEAR(l.sigma, 0.04, 0.04 * 0.05);
  EXPECT_NEAR(a.mean, 0.0, 4.0 * 0.02 / std::sqrt(4000.0));
  EXPECT_NEAR(a.sigma, 0.02, 0.02 * 0.05);
}

TEST(WorldSimDrive, SlipIsSlowWithTheGivenStationarySigma) {
  PhysicsParams physics = ideal_physics();
  physics.linear_slip_sigma = 0.05;
  physics.slip_time_s = 0.05;
  WorldSim sim(room(), with_physics(physics), 4);
  sim.set_pose(Pose2(3.0, 1.5, 0.0));
  std::vector<double> samples;
  double neighbour_gap2 = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const double v = (k % 2 == 0) ? 0.1 : -0.1;
    // Sample once, then let 10 correlation times pass so the samples are independent.
    const MoveResult m = sim.drive(v, 0.0, 0.001);
    const MoveResult next = sim.drive(-v, 0.0, 0.001);
    samples.push_back(m.distance_m / (v * 0.001) - 1.0);
    const double gap = next.distance_m / (-v * 0.001) - 1.0 - samples.back();
    neighbour_gap2 += gap * gap;
    sim.drive(0.0, 0.0, 0.5);
  }
  const Stats s = stats_of(samples);
  EXPECT_NEAR(s.mean, 0.0, 4.0 * 0.05 / std::sqrt(3000.0));
  EXPECT_NEAR(s.sigma, 0.05, 0.05 * 0.06);
  // 1 ms apart (1/50 of the correlation time) the slip has barely moved: gap sigma is
  // 0.05 sqrt(2 (1 - e^-0.02)) = 0.01, a fifth of the slip's own.
  EXPECT_NEAR(std::sqrt(neighbour_gap2 / 3000.0), 0.05 * std::sqrt(2.0 * (1.0 - std::exp(-0.02))),
              0.002);
}

// The defaults are in the spirit of the discrete noise: a 1 m drive is off by about 5%, a quarter
// turn by about 3 degrees (each trial a fresh robot, so a fresh slip).
TEST(WorldSimDrive, DefaultNoiseMatchesTheDiscreteActions) {
  PhysicsParams physics;  // defaults
  physics.wheel_lag_s = 0.0;
  std::vector<double> distance_error, turn_error;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    WorldSim sim(room(), with_physics(physics), seed);
    sim.set_pose(Pose2(1.0, 1.5, 0.0));
    double d = 0.0;
    for (int k = 0; k < 400; ++k) d += sim.drive(0.5, 0.0, 0.005).distance_m;  // 1 m in 2 s
    distance_error.push_back(d - 1.0);
    const double yaw0 = sim.pose().yaw_rad;
    for (int k = 0; k < 100; ++k) sim.drive(0.0, kPi, 0.005);  // a quarter turn in 0.5 s
    turn_error.push_back(wrap_angle_rad(sim.pose().yaw_rad - yaw0 - kPi / 2.0));
  }
  const Stats d = stats_of(distance_error), t = stats_of(turn_error);
  EXPECT_NEAR(d.sigma, 0.05, 0.01);
  EXPECT_NEAR(t.sigma, 3.0 * kPi / 180.0, 0.6 * kPi / 180.0);
}

TEST(WorldSimDrive, HeadingDriftsAsARandomWalkInDistance) {
  PhysicsParams physics = ideal_physics();
  physics.yaw_drift_sigma_rad_per_m = 0.02;
  std::vector<double> yaw;
  WorldSim sim(room(), with_physics(physics), 6);
  for (int trial = 0; trial < 2000; ++trial) {
    sim.set_pose(Pose2(1.0, 1.5, 0.0));
    for (int k = 0; k < 20; ++k) sim.drive(0.5, 0.0, 0.1);  // 1 m
    yaw.push_back(sim.pose().yaw_rad);
  }
  EXPECT_NEAR(stats_of(yaw).sigma, 0.02, 0.02 * 0.05);  // sigma x sqrt(1 m)
}

TEST(WorldSimDrive, StopsAtAWallAndReportsTheCollision) {
  const SimParams p = with_physics(ideal_physics());
  WorldSim sim(room(), p, 1);
  sim.set_pose(Pose2(5.0, 1.5, 0.0));
  MoveResult m;
  int steps = 0;
  while (!m.collided && steps < 1000) {
    m = sim.drive(0.7, 0.0, 0.005);
    ++steps;
  }
  ASSERT_TRUE(m.collided);
  const double stop_x = 6.0 - p.robot_radius_m;  // the east wall, less the radius
  EXPECT_LE(sim.pose().x(), stop_x + 1e-9);
  EXPECT_GE(sim.pose().x(), stop_x - 0.0101);
  EXPECT_TRUE(sim.fits(sim.pose().x(), sim.pose().y()));
  EXPECT_EQ(sim.wheel_speeds().linear_mps, 0.0);  // stalled
  // Pressed against the wall it still turns (a disc turning in place never collides).
  const MoveResult turn = sim.drive(0.7, 1.0, 0.1);
  EXPECT_TRUE(turn.collided);
  EXPECT_NEAR(sim.pose().yaw_rad, 0.1, 1e-12);
  const MoveResult away = sim.drive(-0.5, 0.0, 0.1);
  EXPECT_FALSE(away.collided);
  EXPECT_LT(away.distance_m, 0.0);
}

TEST(WorldSimDrive, DoesNotTunnelThroughAOnePixelWallAtMaxSpeed) {
  PhysicsParams physics = ideal_physics();
  physics.max_linear_mps = 100.0;  // the largest allowed: 10 m in one 0.1 s step
  const SimParams p = with_physics(physics);
  WorldSim sim(room_with_thin_wall(3.0), p, 1);
  ASSERT_FALSE(sim.fits(3.025, 1.5));
  sim.set_pose(Pose2(1.0, 1.5, 0.0));
  const MoveResult m = sim.drive(100.0, 0.0, 0.1);
  EXPECT_TRUE(m.collided);
  EXPECT_LT(sim.pose().x(), 3.0);
  EXPECT_GE(sim.pose().x(), 3.0 - p.robot_radius_m - 0.0101);
  // Also on an arc that sweeps across the wall.
  sim.set_pose(Pose2(2.0, 0.5, 0.0));
  const MoveResult arc = sim.drive(100.0, 10.0, 0.1);
  EXPECT_TRUE(arc.collided);
  EXPECT_LT(sim.pose().x(), 3.0);
}

TEST(WorldSimDrive, FromAPoseThatDoesNotFitItOnlyTurns) {
  WorldSim sim(room(), with_physics(ideal_physics()), 1);
  sim.set_pose(Pose2(0.05, 1.5, 0.0));
  const MoveResult m = sim.drive(0.5, 1.0, 0.1);
  EXPECT_TRUE(m.collided);
  EXPECT_EQ(m.distance_m, 0.0);
  EXPECT_EQ(sim.pose().x(), 0.05);
  EXPECT_NEAR(sim.pose().yaw_rad, 0.1, 1e-12);
  EXPECT_FALSE(sim.drive(0.0, 1.0, 0.1).collided);  // not asked to move
}

std::vector<std::uint64_t> drive_script(WorldSim& sim) {
  sim.set_pose(Pose2(2.0, 1.5, 0.3));
  std::vector<std::uint64_t> out;
  for (int k = 0; k < 500; ++k) {
    const MoveResult m = sim.drive(0.4 * std::sin(k * 0.01), 0.8 * std::cos(k * 0.013), 0.005);
    out.push_back(std::bit_cast<std::uint64_t>(m.distance_m));
  }
  out.push_back(std::bit_cast<std::uint64_t>(sim.pose().x()));
  out.push_back(std::bit_cast<std::uint64_t>(sim.pose().yaw_rad));
  return out;
}

TEST(WorldSimDrive, DeterministicPerSeed) {
  WorldSim a(room(), SimParams{}, 42), b(room(), SimParams{}, 42), c(room(), SimParams{}, 43);
  const auto run_a = drive_script(a);
  EXPECT_EQ(run_a, drive_script(b));
  EXPECT_NE(run_a, drive_script(c));
}

// cmn-sim's discrete trials must not change when something drives: separate streams.
TEST(WorldSimDrive, DrivingLeavesTheDiscreteStreamAlone) {
  WorldSim drove(room(), SimParams{}, 7), did_not(room(), SimParams{}, 7);
  drive_script(drove);
  Scan s1, s2;
  for (WorldSim* sim : {&drove, &did_not}) {
    sim->set_pose(Pose2(2.0, 1.5, 0.0));
    sim->forward(0.4);
    sim->pivot(kPi / 2.0);
  }
  drove.scan(s1);
  did_not.scan(s2);
  EXPECT_EQ(drove.pose().x(), did_not.pose().x());
  EXPECT_EQ(drove.pose().yaw_rad, did_not.pose().yaw_rad);
  for (std::size_t b = 0; b < s1.size(); ++b) {
    EXPECT_EQ(std::bit_cast<std::uint32_t>(s1.ranges_m[b]),
              std::bit_cast<std::uint32_t>(s2.ranges_m[b]));
  }
  EXPECT_EQ(drove.rng()(), did_not.rng()());
}

TEST(WorldSimDrive, BadPhysicsParamsThrowNamingTheKey) {
  struct Case {
    std::string key;
    std::function<void(PhysicsParams&)> spoil;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"physics.max_linear_mps", [](PhysicsParams& p) { p.max_linear_mps = 0.0; }},
      {"physics.max_linear_mps", [](PhysicsParams& p) { p.max_linear_mps = 1000.0; }},
      {"physics.max_angular_radps", [nan](PhysicsParams& p) { p.max_angular_radps = nan; }},
      {"physics.wheel_lag_s", [](PhysicsParams& p) { p.wheel_lag_s = -0.1; }},
      {"physics.step_fraction_sigma", [](PhysicsParams& p) { p.step_fraction_sigma = -1.0; }},
      {"physics.step_turn_fraction_sigma",
       [nan](PhysicsParams& p) { p.step_turn_fraction_sigma = nan; }},
      {"physics.linear_slip_sigma", [](PhysicsParams& p) { p.linear_slip_sigma = -1.0; }},
      {"physics.angular_slip_sigma", [](PhysicsParams& p) { p.angular_slip_sigma = -1.0; }},
      {"physics.slip_time_s", [](PhysicsParams& p) { p.slip_time_s = 0.0; }},
      {"physics.yaw_drift_sigma_rad_per_m",
       [](PhysicsParams& p) { p.yaw_drift_sigma_rad_per_m = -1.0; }},
  };
  for (const Case& c : cases) {
    SimParams p;
    c.spoil(p.physics);
    try {
      WorldSim sim(room(), p, 1);
      ADD_FAILURE() << "no throw for " << c.key;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(c.key));
    }
  }
}

}  // namespace
}  // namespace cmn
