// The depth camera's obstacle memory (daemon/obstacle_memory.hpp): where a return lands in the
// odometry frame, one point per cell, forgetting by age and distance, the capacity, bad returns.

#include "daemon/obstacle_memory.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace cmn {
namespace {

Scan returns(std::initializer_list<std::pair<float, float>> angle_range) {
  Scan s;
  for (const auto& [a, r] : angle_range) {
    s.angles_rad.push_back(a);
    s.ranges_m.push_back(r);
  }
  return s;
}

TEST(ObstacleMemory, AReturnStaysWhereItWasSeenInTheOdometryFrame) {
  ObstacleMemory m({});
  // Facing +y at (1, 2): a return 1 m ahead is at (1, 3), one 0.5 m to the left at (0.5, 2).
  m.add(returns({{0.0f, 1.0f}, {static_cast<float>(std::numbers::pi / 2), 0.5f}}), {1.0, 2.0, std::numbers::pi / 2}, 0.0);
  ASSERT_EQ(m.size(), 2u);
  bool ahead = false, left = false;
  for (const RememberedObstacle& p : m.points()) {
    ahead = ahead || (std::abs(p.x_m - 1.0) < 1e-6 && std::abs(p.y_m - 3.0) < 1e-6);
    left = left || (std::abs(p.x_m - 0.5) < 1e-6 && std::abs(p.y_m - 2.0) < 1e-6);
  }
  EXPECT_TRUE(ahead);
  EXPECT_TRUE(left);
  // The robot drives up to it: the point is still there, though the camera would no longer see it.
  m.forget({1.0, 2.7, std::numbers::pi / 2}, 5.0);
  EXPECT_EQ(m.size(), 2u);
}

TEST(ObstacleMemory, OnePointPerCellTheNewestSighting) {
  ObstacleMemory m({});
  m.add(returns({{0.0f, 1.000f}}), {0.0, 0.0, 0.0}, 1.0);
  m.add(returns({{0.0f, 1.010f}}), {0.0, 0.0, 0.0}, 2.0);  // the same 5 cm cell
  ASSERT_EQ(m.size(), 1u);
  EXPECT_DOUBLE_EQ(m.points()[0].seen_s, 2.0);
  EXPECT_NEAR(m.points()[0].x_m, 1.01, 1e-6);
  m.add(returns({{0.0f, 1.2f}}), {0.0, 0.0, 0.0}, 3.0);  // another cell
  ASSERT_EQ(m.size(), 2u);
  EXPECT_DOUBLE_EQ(m.points()[0].seen_s, 3.0);  // newest first
}

TEST(ObstacleMemory, ForgetsWhatAgedOrLiesFarBehindButNotWhatTheRobotStandsAt) {
  ObstacleMemoryParams p;
  p.memory_s = 30.0;
  p.radius_m = 2.5;
  p.keep_near_m = 1.0;
  ObstacleMemory m(p);
  m.add(returns({{0.0f, 1.5f}}), {0.0, 0.0, 0.0}, 0.0);
  m.add(returns({{0.0f, 2.0f}}), {0.0, 0.0, 0.0}, 10.0);
  m.forget({0.0, 0.0, 0.0}, 30.0);  // exactly memory_s old: kept
  EXPECT_EQ(m.size(), 2u);
  m.forget({0.0, 0.0, 0.0}, 30.5);  // the first is older than memory_s, and 1.5 m off
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(m.points()[0].x_m, 2.0, 1e-6);
  // The robot drove up to the second: aged but 0.5 m ahead, it stays while the robot is there...
  m.forget({1.5, 0.0, 0.0}, 100.0);
  EXPECT_EQ(m.size(), 1u);
  // ...and goes once the robot has left it 1 m behind.
  m.forget({0.9, 0.0, 0.0}, 101.0);
  EXPECT_EQ(m.size(), 0u);
  // Far behind goes at once, aged or not.
  m.add(returns({{0.0f, 1.0f}}), {0.0, 0.0, 0.0}, 200.0);
  m.forget({-1.6, 0.0, 0.0}, 200.0);  // 2.6 m from it
  EXPECT_EQ(m.size(), 0u);
}

TEST(ObstacleMemory, KeepsTheNewestUpToItsCapacity) {
  ObstacleMemoryParams p;
  p.capacity = 3;
  ObstacleMemory m(p);
  for (int i = 0; i < 5; ++i) m.add(returns({{0.0f, 0.5f + 0.1f * static_cast<float>(i)}}), {0.0, 0.0, 0.0}, i);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_DOUBLE_EQ(m.points()[0].seen_s, 4.0);
  EXPECT_DOUBLE_EQ(m.points()[2].seen_s, 2.0);
  // A dropped point is gone for good: seeing another does not bring it back.
  m.add(returns({{0.0f, 1.6f}}), {0.0, 0.0, 0.0}, 5.0);
  ASSERT_EQ(m.size(), 3u);
  for (const RememberedObstacle& q : m.points()) EXPECT_GE(q.seen_s, 3.0);
}

TEST(ObstacleMemory, SkipsBadReturnsAndKeepsNothingWithoutAMemory) {
  ObstacleMemory m({});
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  m.add(returns({{0.0f, nan}, {0.0f, inf}, {0.0f, 0.0f}, {0.0f, -1.0f}, {nan, 1.0f}}), {0.0, 0.0, 0.0}, 0.0);
  EXPECT_EQ(m.size(), 0u);
  ObstacleMemoryParams none;
  none.memory_s = 0.0;
  ObstacleMemory off(none);
  off.add(returns({{0.0f, 1.0f}}), {0.0, 0.0, 0.0}, 0.0);
  EXPECT_EQ(off.size(), 0u);
}

TEST(ObstacleMemory, RefusesBadParamsNamingThem) {
  const auto says = [](ObstacleMemoryParams p, const std::string& field) {
    try {
      ObstacleMemory m(p);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  ObstacleMemoryParams p;
  p.memory_s = -1.0;
  says(p, "memory_s");
  p = {};
  p.radius_m = 0.0;
  says(p, "radius_m");
  p = {};
  p.cell_m = std::numeric_limits<double>::quiet_NaN();
  says(p, "cell_m");
  p = {};
  p.capacity = 0;
  says(p, "capacity");
  p = {};
  p.keep_near_m = 3.0;
  says(p, "keep_near_m");
}

}  // namespace
}  // namespace cmn
