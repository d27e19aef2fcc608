#include "daemon/navigator.hpp"

#include <gtest/gtest.h>

#include "tests/support/map_text.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cmn {
namespace {

using cmn::testing::from_rows;

// A 360-beam scan of a point obstacle set: beams hitting nothing return +inf.
// Walls 5 m away all round (outside the local grid, so they draw nothing in it), and the given
// returns in front of them.
Scan scan_with_returns(const std::vector<std::pair<double, double>>& angle_range) {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    s.angles_rad.push_back(static_cast<float>(i * std::numbers::pi / 180.0));
    s.ranges_m.push_back(5.0f);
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

TEST(Navigator, ABlindScanIsAWallAheadNotAClearWay) {
  // The LiDAR stamps scans but sees nothing (spinning up, a dirty window): no forward.
  Scan blind = scan_with_returns({});
  std::fill(blind.ranges_m.begin(), blind.ranges_m.end(), 0.0f);
  DiscreteNavigator nav(kRoom, NavigatorParams{}, {1, 1});
  const Decision d = nav.step(blind);
  EXPECT_TRUE(d.wall_ahead);
  EXPECT_NE(d.action, Action::kForward);
  // Likewise with every return out of range.
  std::fill(blind.ranges_m.begin(), blind.ranges_m.end(), std::numeric_limits<float>::infinity());
  DiscreteNavigator nav2(kRoom, NavigatorParams{}, {1, 1});
  EXPECT_TRUE(nav2.step(blind).wall_ahead);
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

TEST(Navigator, KeepsTurningTheSameWayWhenEveryWayItTriesIsBlocked) {
  // Walls close ahead whichever way the robot faces (a return 0.3 m away every degree): after
  // max_consecutive_turns it must not alternate left and right, which would never find a way out.
  std::vector<std::pair<double, double>> ring;
  for (int i = 0; i < 360; ++i) ring.emplace_back(i * std::numbers::pi / 180.0, 0.3);
  NavigatorParams p;
  DiscreteNavigator nav(kRoom, p, {1, 1});
  std::vector<Action> actions;
  for (int i = 0; i < 12; ++i) {
    const Decision d = nav.step(scan_with_returns(ring));
    EXPECT_TRUE(d.wall_ahead);
    ASSERT_NE(d.action, Action::kForward);
    actions.push_back(d.action);
    nav.executed(d.action, 0.0, false);
  }
  for (std::size_t i = static_cast<std::size_t>(p.policy.max_consecutive_turns) + 1; i < actions.size(); ++i)
    EXPECT_EQ(actions[i], actions[i - 1]) << "turn " << i;
}

// A rectangular room's walls seen from its middle, turned by `yaw_rad` in the robot frame.
Scan room_scan(double yaw_rad) {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    const double a = i * std::numbers::pi / 180.0, w = a + yaw_rad;
    const double r = std::min(1.5 / std::max(1e-9, std::abs(std::cos(w))), 1.0 / std::max(1e-9, std::abs(std::sin(w))));
    s.angles_rad.push_back(static_cast<float>(a));
    s.ranges_m.push_back(static_cast<float>(r));
  }
  return s;
}

TEST(Navigator, ReportsTheHeadingTrimThatLinesItUpWithTheWalls) {
  NavigatorParams p;
  DiscreteNavigator nav(kRoom, p, {1, 1});
  // The walls appear turned 4 degrees clockwise: the robot is 4 degrees counter-clockwise of them
  // and should turn back by 4 degrees.
  const double four = 4.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(nav.step(room_scan(four)).heading_trim_rad, -four, 0.5 * std::numbers::pi / 180.0);
  EXPECT_NEAR(nav.step(room_scan(-four)).heading_trim_rad, four, 0.5 * std::numbers::pi / 180.0);
  // 20 degrees off, after the first trim, is not a drift of a cardinal heading: no trim.
  EXPECT_EQ(nav.step(room_scan(20.0 * std::numbers::pi / 180.0)).heading_trim_rad, 0.0);
  p.policy.heading_trim_max_rad = 0.0;  // disabled
  DiscreteNavigator off(kRoom, p, {1, 1});
  EXPECT_EQ(off.step(room_scan(four)).heading_trim_rad, 0.0);
}

// A robot put down 30 degrees off the walls, whose first scan shows none (a circular view:
// dominant_wall_direction_rad finds no direction), must still line up once walls appear: the
// first trim may be up to 44 degrees. After it, 30 degrees is again too far for a trim; and
// relocalize() (the robot may have been carried off) allows a large one again.
Scan circle_scan() {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    s.angles_rad.push_back(static_cast<float>(i * std::numbers::pi / 180.0));
    s.ranges_m.push_back(1.2f);
  }
  return s;
}

TEST(Navigator, LinesUpWithTheFirstWallsItSeesAtAnyAngle) {
  const double thirty = 30.0 * std::numbers::pi / 180.0, tol = 0.5 * std::numbers::pi / 180.0;
  NavigatorParams p;
  DiscreteNavigator nav(kRoom, p, {1, 1});
  EXPECT_EQ(nav.step(circle_scan()).heading_trim_rad, 0.0);  // no walls to line up with
  EXPECT_NEAR(nav.step(room_scan(thirty)).heading_trim_rad, -thirty, tol);
  EXPECT_EQ(nav.step(room_scan(thirty)).heading_trim_rad, 0.0);  // lined up once: back to 16 degrees
  nav.relocalize();
  EXPECT_NEAR(nav.step(room_scan(-thirty)).heading_trim_rad, thirty, tol);
  // The baseline: without it, the first trim is bounded like every other.
  p.policy.align_at_start = false;
  DiscreteNavigator bounded(kRoom, p, {1, 1});
  EXPECT_EQ(bounded.step(room_scan(thirty)).heading_trim_rad, 0.0);
}

// A scan from inside an axis-aligned box whose walls are these distances away (robot facing east).
Scan box_scan(double east, double north, double west, double south) {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    const double a = i * std::numbers::pi / 180.0, c = std::cos(a), sn = std::sin(a);
    double r = std::numeric_limits<double>::infinity();
    if (c > 1e-9) r = std::min(r, east / c);
    if (c < -1e-9) r = std::min(r, -west / c);
    if (sn > 1e-9) r = std::min(r, north / sn);
    if (sn < -1e-9) r = std::min(r, -south / sn);
    s.angles_rad.push_back(static_cast<float>(a));
    s.ranges_m.push_back(static_cast<float>(r));
  }
  return s;
}

NavigatorParams facing_east_known() {
  NavigatorParams p;
  p.filter.known_heading = true;  // the one layer faces east
  p.policy.heading_trim_max_rad = 0.0;
  return p;
}

// A room with a corridor running east to a dead end.
CoarseMap room_with_corridor() {
  return from_rows({
      "############",
      "#....#######",
      "#..........#",
      "#....#######",
      "############",
  });
}

// The belief settles at a corridor's dead end; then the robot sees open floor all round, which fits
// the dead end worse than it fits a random cell (the room at the other end): the truth is lost,
// and the navigator mixes uniform back in (NavigatorParams::collapse_mix), unless told not to.
TEST(Navigator, MixesUniformBackInWhenTheScanFitsTheBeliefWorseThanARandomPlace) {
  const CoarseMap room_and_corridor = room_with_corridor();
  const double half = kDefaultCellM / 2;
  const Scan dead_end = box_scan(half, half, 9 * half, half);
  const Scan open = box_scan(5 * half, 5 * half, 5 * half, 5 * half);
  for (const double mix : {0.3, 0.0}) {
    NavigatorParams p = facing_east_known();
    p.collapse_mix = mix;
    DiscreteNavigator nav(room_and_corridor, p, {2, 1});
    const Decision first = nav.step(dead_end);
    ASSERT_TRUE(first.measured);
    EXPECT_FALSE(first.recovering);
    EXPECT_NEAR(first.log_evidence, first.log_uniform_evidence, 1e-9);  // a uniform belief
    for (int i = 0; i < 20; ++i) {  // more looks at the dead end, a few centimetres apart
      nav.executed(Action::kForward, 0.06, false);
      const Decision d = nav.step(dead_end);
      ASSERT_TRUE(d.measured);
      EXPECT_FALSE(d.recovering);
    }
    ASSERT_GT(nav.filter().mass_of({2, 10}), 0.9);
    nav.executed(Action::kForward, 0.06, false);
    const Decision second = nav.step(open);
    ASSERT_TRUE(second.measured);
    EXPECT_LT(second.log_evidence - second.log_uniform_evidence, p.collapse_log_ratio);
    EXPECT_EQ(second.recovering, mix > 0.0) << "mix " << mix;
    // Mixed or not shows in the mass the dead end keeps.
    const double kept = nav.filter().mass_of({2, 10});
    if (mix > 0.0) EXPECT_LT(kept, 0.8); else EXPECT_GT(kept, 0.8);
  }
}

// After a kidnapping the new place can fit badly everywhere, the belief's place included: the
// uniform evidence falls with the belief's and the collapse rule above stays quiet. The fall of
// the evidence below what it had been while tracking (NavigatorParams::fit_drop_nats) still says
// the truth is lost.
TEST(Navigator, MixesUniformBackInWhenTheFitFallsFarBelowWhatItHasBeen) {
  const CoarseMap room_and_corridor = room_with_corridor();
  const double half = kDefaultCellM / 2;
  const Scan dead_end = box_scan(half, half, 9 * half, half);
  const Scan wider = box_scan(half, 3 * half, 9 * half, 3 * half);  // the walls beside it stepped back
  for (const double drop : {0.2, 0.0}) {
    NavigatorParams p = facing_east_known();
    p.fit_drop_nats = drop;
    DiscreteNavigator nav(room_and_corridor, p, {2, 1});
    nav.step(dead_end);
    for (int i = 0; i < 20; ++i) {
      nav.executed(Action::kForward, 0.06, false);
      const Decision d = nav.step(dead_end);
      ASSERT_TRUE(d.measured);
      EXPECT_FALSE(d.recovering) << "tracking: the fit holds";
    }
    ASSERT_GT(nav.filter().mass_of({2, 10}), 0.9);
    nav.executed(Action::kForward, 0.06, false);
    const Decision d = nav.step(wider);
    ASSERT_TRUE(d.measured);
    EXPECT_GT(d.log_evidence - d.log_uniform_evidence, p.collapse_log_ratio) << "the collapse rule does not fire";
    EXPECT_EQ(d.recovering, drop > 0.0) << "drop " << drop;
    const double kept = nav.filter().mass_of({2, 10});
    if (drop > 0.0) EXPECT_LT(kept, 0.8); else EXPECT_GT(kept, 0.8);
  }
}

TEST(Navigator, ArrivesNextToAGoalItCannotEnter) {
  // Two free cells; the goal is the east one. The robot stands in the west one facing the goal
  // (walls half a cell away north, south and west, the east wall a cell and a half away) and
  // something the map does not show blocks the way 0.3 m ahead: it is as close as it can get.
  const CoarseMap two = from_rows({"####", "#..#", "####"});
  const double half = kDefaultCellM / 2;
  Scan s = box_scan(3 * half, half, half, half);
  for (int i = -8; i <= 8; ++i) s.ranges_m[static_cast<std::size_t>((i + 360) % 360)] = 0.3f;
  NavigatorParams p = facing_east_known();
  DiscreteNavigator nav(two, p, {1, 2});
  const Decision d = nav.step(s);
  ASSERT_EQ(d.estimate.cell, (CellIndex{1, 1}));
  EXPECT_TRUE(d.wall_ahead);
  EXPECT_EQ(d.mode, NavMode::kArrived);
  // Without the rule the estimate must be on the goal itself, and the robot turns away instead.
  p.policy.arrive_when_goal_blocked = false;
  DiscreteNavigator strict(two, p, {1, 2});
  const Decision ds = strict.step(s);
  EXPECT_NE(ds.mode, NavMode::kArrived);
  EXPECT_NE(ds.action, Action::kForward);
}

TEST(Navigator, OnTheGoalButUnsureItDrivesOnToAWallInsteadOfTurningBack) {
  // A long corridor where every cell looks alike: the estimate reaches the goal while the belief
  // is spread along the corridor. With seek_evidence_at_goal it keeps driving (to the corridor's
  // end, where the scan says where it is); without it, it turns back to the goal at once.
  const CoarseMap corridor = from_rows({"############", "#..........#", "############"});
  const double half = kDefaultCellM / 2;
  const Scan open = box_scan(50.0, half, 50.0, half);
  for (const bool seek : {true, false}) {
    NavigatorParams p = facing_east_known();
    p.policy.explore_below_p = 0.0;  // plan from any estimate
    p.policy.seek_evidence_at_goal = seek;
    DiscreteNavigator nav(corridor, p, {1, 1});
    const Decision first = nav.step(open);
    nav.set_goal(first.estimate.cell);
    Decision d = nav.step(open);
    ASSERT_EQ(d.estimate.cell, first.estimate.cell);
    ASSERT_NE(d.mode, NavMode::kArrived) << "the corridor's belief is not confident";
    ASSERT_EQ(d.action, Action::kForward);
    nav.executed(d.action, kDefaultCellM, false);
    d = nav.step(open);
    EXPECT_NE(d.estimate.cell, first.estimate.cell);
    if (seek) EXPECT_EQ(d.action, Action::kForward) << "seeking evidence";
    else EXPECT_NE(d.action, Action::kForward) << "back to the goal";
  }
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
  p = NavigatorParams{};
  p.policy.heading_trim_max_rad = 1.0;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
  p = NavigatorParams{};
  p.policy.confidence_radius_cells = -1;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
  p = NavigatorParams{};
  p.odometry_sigma_fraction = -0.1;
  EXPECT_THROW(DiscreteNavigator(kRoom, p, {1, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
