#include "daemon/navigator.hpp"

#include <gtest/gtest.h>

#include "tests/support/map_text.hpp"

#include <cmath>
#include <numbers>

namespace cmn {
namespace {

using cmn::testing::from_rows;

// A 360-beam scan of a point obstacle set: beams hitting nothing return +inf.
Scan scan_with_returns(const std::vector<std::pair<double, double>>& angle_range) {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    s.angles_rad.push_back(static_cast<float>(i * std::numbers::pi / 180.0));
    s.ranges_m.push_back(std::numeric_limits<float>::infinity());
  }
  for (const auto& [a, r] : angle_range) {
    const int i = static_cast<int>(std::lround(a * 180.0 / std::numbers::pi + 360.0)) % 360;
    s.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(r);
  }
  return s;
}

const CoarseMap kRoom = from_rows({
    "##########",
    "#........#",
    "#........#",
    "#...##...#",
    "#........#",
    "##########",
});

TEST(Navigator, ExploresForwardWhenTheCorridorIsClear) {
  DiscreteNavigator nav(kRoom, NavigatorParams{}, {1, 1});
  const Decision d = nav.step(scan_with_returns({}));
  EXPECT_TRUE(d.measured);
  EXPECT_EQ(d.mode, NavMode::kExploring);  // a uniform belief is not confident
  EXPECT_FALSE(d.wall_ahead);
  EXPECT_EQ(d.action, Action::kForward);
}

TEST(Navigator, ASmallObstacleInTheSweptCorridorForbidsForward) {
  // One return 0.45 m ahead, 0.1 m to the side: too small to fill the front ninth of the local
  // grid, but inside the corridor a 0.18 m disc sweeps over a 0.43 m step.
  const double a = std::atan2(0.1, 0.45), r = std::hypot(0.1, 0.45);
  DiscreteNavigator nav(kRoom, NavigatorParams{}, {1, 1});
  const Decision d = nav.step(scan_with_returns({{a, r}}));
  EXPECT_TRUE(d.wall_ahead);
  EXPECT_NE(d.action, Action::kForward);
  // The same obstacle 0.4 m to the side is no reason to stop.
  DiscreteNavigator nav2(kRoom, NavigatorParams{}, {1, 1});
  const Decision d2 = nav2.step(scan_with_returns({{std::atan2(0.4, 0.45), std::hypot(0.4, 0.45)}}));
  EXPECT_FALSE(d2.wall_ahead);
  EXPECT_EQ(d2.action, Action::kForward);
}

TEST(Navigator, MeasuresOnlyAfterTranslating) {
  DiscreteNavigator nav(kRoom, NavigatorParams{}, {1, 1});
  EXPECT_TRUE(nav.step(scan_with_returns({})).measured);
  nav.executed(Action::kTurnLeft, 0.0, false);
  EXPECT_FALSE(nav.step(scan_with_returns({})).measured);  // same spot: same evidence
  nav.executed(Action::kForward, 0.43, false);
  EXPECT_TRUE(nav.step(scan_with_returns({})).measured);
}

TEST(Navigator, TurnsAfterABlockedForward) {
  DiscreteNavigator nav(kRoom, NavigatorParams{}, {1, 1});
  nav.step(scan_with_returns({}));
  nav.executed(Action::kForward, 0.02, true);
  const Decision d = nav.step(scan_with_returns({}));
  EXPECT_NE(d.action, Action::kForward);
}

TEST(Navigator, NeverTurnsInPlaceForever) {
  NavigatorParams p;
  DiscreteNavigator nav(kRoom, p, {1, 1});
  int turns_in_a_row = 0, worst = 0;
  for (int i = 0; i < 20; ++i) {
    const Decision d = nav.step(scan_with_returns({}));
    turns_in_a_row = d.action == Action::kForward ? 0 : turns_in_a_row + 1;
    worst = std::max(worst, turns_in_a_row);
    nav.executed(d.action, d.action == Action::kForward ? 0.43 : 0.0, false);
  }
  EXPECT_LE(worst, p.policy.max_consecutive_turns);
}

TEST(Navigator, BadParametersAndGoalsAreRejected) {
  EXPECT_THROW(DiscreteNavigator(kRoom, NavigatorParams{}, {0, 0}), std::invalid_argument);   // a wall
  EXPECT_THROW(DiscreteNavigator(kRoom, NavigatorParams{}, {3, 4}), std::invalid_argument);   // a table
  EXPECT_THROW(DiscreteNavigator(kRoom, NavigatorParams{}, {40, 4}), std::invalid_argument);  // off the map
  NavigatorParams p;
  p.step_m = 0.0;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
  p = NavigatorParams{};
  p.policy.arrive_above_p = 1.5;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
  p = NavigatorParams{};
  p.robot_radius_m = -1.0;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
