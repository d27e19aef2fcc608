#include "daemon/continuous_navigator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include "tests/support/coarse_raycast.hpp"
#include "tests/support/map_text.hpp"
#include "tests/support/test_room.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;
using cmn::testing::raycast_scan;
constexpr double kPi = std::numbers::pi;

CoarseMap room() { return cmn::testing::l_room(); }

// A unicycle on the coarse map at `m_per_cell`, driven by the navigator at 5 Hz; odometry with
// 2% and 1 degree per metre of error. Returns the step at which arrival was declared (-1 if
// never) and where the robot really was then.
struct DriveResult {
  int arrived_at = -1;
  CellIndex true_cell;
  int collisions = 0;
};
DriveResult drive(ContinuousNavigator& nav, const CoarseMap& map, double x, double y, double yaw, double m_per_cell,
          int steps, std::uint64_t seed) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<double> g(0.0, 1.0);
  Pose2 odom;
  DriveResult run;
  const double dt = 0.2;
  for (int k = 0; k < steps; ++k) {
    const Scan scan = raycast_scan(map, x, y, yaw, m_per_cell, 180, 8.0, 0.02, &rng);
    const ContinuousDecision d = nav.step(odom, scan);
    run.true_cell = {static_cast<int>(std::floor(y)), static_cast<int>(std::floor(x))};
    if (d.mode == ContinuousMode::kArrived) {
      run.arrived_at = k;
      return run;
    }
    // The world: move unless the next position is inside a wall (then stay: a bump).
    const double v = d.linear_mps, w = d.angular_radps;
    const double nyaw = yaw + w * dt;
    const double nx = x + v * dt / m_per_cell * std::cos(nyaw), ny = y - v * dt / m_per_cell * std::sin(nyaw);
    const bool free = map.is_free({static_cast<int>(std::floor(ny)), static_cast<int>(std::floor(nx))});
    const double moved = free ? v * dt : 0.0;
    run.collisions += free ? 0 : 1;
    if (free) {
      x = nx;
      y = ny;
    }
    yaw = nyaw;
    // Odometry: what the wheels say, with its own error.
    odom = odom * Pose2(moved * (1.0 + 0.02 * g(rng)), 0.0, w * dt + 0.017 * moved * g(rng));
  }
  return run;
}

TEST(ContinuousNavigator, LocalizesFromNothingDrivesToTheGoalAndDeclaresArrivalThere) {
  const CoarseMap map = room();
  int arrived_right = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    ContinuousNavigatorParams p;
    ContinuousNavigator nav(map, p, {8, 10}, seed);  // the corridor's east end
    const DriveResult r = drive(nav, map, 2.5 + static_cast<double>(seed), 1.5, 0.7 * static_cast<double>(seed), 0.4, 600, seed);
    arrived_right += r.arrived_at >= 0 && chebyshev(r.true_cell, {8, 10}) <= 1 ? 1 : 0;
  }
  EXPECT_GE(arrived_right, 3);
}

TEST(ContinuousNavigator, BothTrackingLawsReachTheGoalFromAKnownStart) {
  const CoarseMap map = room();
  for (const auto kind : {TrackerKind::kThesis, TrackerKind::kRegulatedPurePursuit}) {
    ContinuousNavigatorParams p;
    p.tracker.kind = kind;
    p.filter.scale_min_m_per_cell = p.filter.scale_max_m_per_cell = 0.4;  // the scale given
    ContinuousNavigator nav(map, p, {8, 10}, 3);
    const DriveResult r = drive(nav, map, 2.5, 1.5, 0.0, 0.4, 600, 3);
    EXPECT_GE(r.arrived_at, 0) << tracker_kind_name(kind);
    EXPECT_LE(chebyshev(r.true_cell, {8, 10}), 1) << tracker_kind_name(kind);
  }
}

TEST(ContinuousNavigator, ExploresWhileNotConfidentAndStandsStillOnABlindScan) {
  const CoarseMap map = room();
  ContinuousNavigator nav(map, ContinuousNavigatorParams{}, {8, 10}, 1);
  const ContinuousDecision first = nav.step(Pose2(), raycast_scan(map, 6.5, 5.5, 0.0, 0.4, 180));
  EXPECT_EQ(first.mode, ContinuousMode::kLocalizing);
  EXPECT_TRUE(first.filter_updated);
  EXPECT_GT(std::abs(first.linear_mps) + std::abs(first.angular_radps), 0.0);
  Scan blind;
  blind.angles_rad = {0.0f, 1.0f, -1.0f};
  blind.ranges_m = {std::nanf(""), 0.0f, std::nanf("")};
  ContinuousNavigator fresh(map, ContinuousNavigatorParams{}, {8, 10}, 1);
  const ContinuousDecision d = fresh.step(Pose2(), blind);
  EXPECT_EQ(d.linear_mps, 0.0);
  EXPECT_EQ(d.angular_radps, 0.0);
}

TEST(ContinuousNavigator, UpdatesTheFilterOnlyAfterMovingFarEnough) {
  const CoarseMap map = room();
  ContinuousNavigator nav(map, ContinuousNavigatorParams{}, {8, 10}, 1);
  const Scan scan = raycast_scan(map, 6.5, 5.5, 0.0, 0.4, 180);
  EXPECT_TRUE(nav.step(Pose2(), scan).filter_updated);
  EXPECT_FALSE(nav.step(Pose2(0.02, 0.0, 0.0), scan).filter_updated);
  EXPECT_TRUE(nav.step(Pose2(0.06, 0.0, 0.0), scan).filter_updated);
  EXPECT_TRUE(nav.step(Pose2(0.06, 0.0, 0.15), scan).filter_updated);
}

TEST(ContinuousNavigator, RefusesAGoalThatIsNotFreeAndBadParams) {
  const CoarseMap map = room();
  try {
    ContinuousNavigator nav(map, ContinuousNavigatorParams{}, {0, 0}, 1);
    FAIL() << "accepted a wall cell as the goal";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not a free cell"), std::string::npos);
  }
  EXPECT_THROW(ContinuousNavigator(map, ContinuousNavigatorParams{}, {50, 50}, 1), std::invalid_argument);
  ContinuousNavigatorParams p;
  p.explore_linear_mps = 0.0;
  EXPECT_THROW(ContinuousNavigator(map, p, {8, 10}, 1), std::invalid_argument);
  p = {};
  p.filter.scale_min_m_per_cell = -1.0;
  EXPECT_THROW(ContinuousNavigator(map, p, {8, 10}, 1), std::invalid_argument);
  p = {};
  p.tracker.k_p = -1.0;
  EXPECT_THROW(ContinuousNavigator(map, p, {8, 10}, 1), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
