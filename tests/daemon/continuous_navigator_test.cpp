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
  int rivals_found = 0;  // steps whose check for rivals contested the estimate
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
    run.rivals_found += d.rival.contested ? 1 : 0;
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

// Something the map does not show (a box, its face 0.3 cells into the goal cell); the robot comes
// along the corridor to 0.8 cells short of it, facing it, and gets no closer (its odometry stops). Held there, it
// arrives: the goal cannot be entered. With the goal cell clear ahead (the wall behind it does
// not count) it does not.
TEST(ContinuousNavigator, HeldShortOfAGoalThatCannotBeEnteredIsArrival) {
  const CoarseMap map = room();
  const CellIndex goal{8, 11};  // the corridor's east end, a wall behind it
  // The scan from (x, y) facing east, with a box's face across the middle of the goal cell.
  auto scan_at = [&](double x, double y, bool box) {
    Scan scan = raycast_scan(map, x, y, 0.0, 0.4, 360);
    if (!box) return scan;
    for (std::size_t k = 0; k < scan.ranges_m.size(); ++k) {
      const double a = scan.angles_rad[k];
      if (std::cos(a) <= 0.0) continue;
      const double t = (11.3 - x) / std::cos(a);  // cells to the face
      const double at_row = y - t * std::sin(a);
      if (at_row > 8.2 && at_row < 8.8 && t * 0.4 < scan.ranges_m[k]) scan.ranges_m[k] = static_cast<float>(t * 0.4);
    }
    return scan;
  };
  for (const bool goal_blocked : {true, false}) {
    ContinuousNavigatorParams p;
    p.filter.scale_min_m_per_cell = p.filter.scale_max_m_per_cell = 0.4;
    ContinuousNavigator nav(map, p, goal, 2);
    // Carried along row 8 from x 2.5 to 10.2 cells (4 cm a step), whatever the navigator asks.
    double x = 2.5;
    for (; x < 10.2; x += 0.1) {
      const ContinuousDecision d = nav.step(Pose2((x - 2.5) * 0.4, 0.0, 0.0), scan_at(x, 8.5, goal_blocked));
      ASSERT_NE(d.mode, ContinuousMode::kArrived) << "at x " << x;
    }
    const Pose2 held((x - 2.5) * 0.4, 0.0, 0.0);
    const Scan scan = scan_at(x, 8.5, goal_blocked);
    int arrived_at = -1;
    bool confident = true;
    for (int k = 0; k < 60 && arrived_at < 0; ++k) {
      const ContinuousDecision d = nav.step(held, scan);
      confident = confident && d.estimate.confident;
      if (d.mode == ContinuousMode::kArrived) arrived_at = k;
    }
    ASSERT_TRUE(confident) << "the test needs a localized robot";
    if (goal_blocked) {
      EXPECT_GE(arrived_at, p.held_steps - 1) << "arrival only once held";
    } else {
      EXPECT_EQ(arrived_at, -1) << "nothing blocks the goal: not there yet";
    }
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

// What holds the robot is its footprint's corridor (the control loop's obstacle stop), not only
// the cone ahead: a leg 0.6 rad off the nose and 0.3 m away blocks the way, and exploring turns
// in place before it.
TEST(ContinuousNavigator, ClearanceIsTheFootprintsCorridorNotOnlyTheConeAhead) {
  const CoarseMap map = room();
  auto open_scan = [] {
    Scan s;
    for (int k = 0; k < 360; ++k) {
      s.angles_rad.push_back(static_cast<float>(-kPi + 2.0 * kPi * k / 360.0));
      s.ranges_m.push_back(3.0f);
    }
    return s;
  };
  auto first_step = [&](const Scan& s) {
    ContinuousNavigator nav(map, ContinuousNavigatorParams{}, {8, 10}, 1);
    return nav.step(Pose2(), s);
  };
  const ContinuousDecision open = first_step(open_scan());
  ASSERT_EQ(open.mode, ContinuousMode::kLocalizing);
  EXPECT_NEAR(open.clearance_m, 3.0, 0.01);  // the corridor: 3 m a few degrees off the nose
  EXPECT_GT(open.linear_mps, 0.0);
  Scan leg = open_scan();
  leg.ranges_m[180 + 34] = 0.3f;  // 34 degrees (0.59 rad) left of the nose
  const ContinuousDecision held = first_step(leg);
  EXPECT_NEAR(held.clearance_m, 0.3 * std::cos(34.0 * kPi / 180.0), 1e-3);
  EXPECT_EQ(held.linear_mps, 0.0);
  EXPECT_NE(held.angular_radps, 0.0);
  Scan beside = open_scan();
  beside.ranges_m[180 + 60] = 0.3f;  // 60 degrees left: 0.26 m to the side, outside the corridor
  EXPECT_NEAR(first_step(beside).clearance_m, 3.0, 0.01);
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

// Odometry alone never carries the estimate into an arrival: when it reaches the goal between
// filter updates, the scan of that step is measured first. A robot carried off at that moment
// (its wheels still report the last few centimetres) does not arrive; one that is there does.
TEST(ContinuousNavigator, ArrivesOnlyWhenTheScanOfThatStepAgrees) {
  const CoarseMap map = room();
  for (const bool carried_off : {false, true}) {
    ContinuousNavigatorParams p;
    p.filter.scale_min_m_per_cell = p.filter.scale_max_m_per_cell = 0.4;
    p.update_min_d_m = 0.3;
    ContinuousNavigator nav(map, p, {8, 10}, 3);
    // Localize in place west of the goal cell, turning left and back to face east.
    const double x = 9.75, y = 8.5;
    double yaw = 0.0;
    ContinuousDecision d;
    for (int k = 0; k < 24; ++k) {
      yaw += k < 12 ? 0.15 : -0.15;
      d = nav.step(Pose2(0.0, 0.0, yaw), raycast_scan(map, x, y, yaw, 0.4, 180));
    }
    ASSERT_TRUE(d.estimate.confident);
    ASSERT_NE(d.mode, ContinuousMode::kArrived);
    // 0.2 m east (half a cell), under update_min_d_m: the carried estimate enters the goal cell.
    const Pose2 odom(0.2, 0.0, yaw);
    const Scan scan = carried_off ? raycast_scan(map, 2.5, 1.5, 1.0, 0.4, 180) : raycast_scan(map, x + 0.5, y, yaw, 0.4, 180);
    d = nav.step(odom, scan);
    EXPECT_TRUE(d.filter_updated) << carried_off;
    EXPECT_EQ(d.mode == ContinuousMode::kArrived, !carried_off) << continuous_mode_name(d.mode);
    // The arrival came after the check for rivals, which found none.
    EXPECT_EQ(d.rival.checked, !carried_off);
    EXPECT_FALSE(d.rival.contested);
  }
}

// A room that looks the same turned half round, with the clustering's honesty rule loosened so
// that the filter calls one of the two places confident: the check of rivals still holds the
// arrival back, because the mirror place fits the recent scans as well. Without it the robot
// arrives, at the goal or at its mirror.
TEST(ContinuousNavigator, NoArrivalWhileAMirrorPlaceFitsTheRecentScansAsWell) {
  const CoarseMap map = cmn::testing::mirror_room();
  const CellIndex goal{2, 3};
  for (const bool check : {false, true}) {
    int arrivals = 0, rivals_found = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      ContinuousNavigatorParams p;
      p.filter.scale_min_m_per_cell = p.filter.scale_max_m_per_cell = 0.4;
      p.filter.confident_mass = 0.3;
      p.filter.confident_second_mass = 0.99;
      p.filter.rival_window_scans = check ? 8 : 0;
      p.filter.rival_margin_nats = -1.0;  // a mirror fits exactly as well, up to noise
      ContinuousNavigator nav(map, p, goal, seed);
      const DriveResult r = drive(nav, map, 8.5, 4.5, 2.5, 0.4, 400, seed);
      arrivals += r.arrived_at >= 0 ? 1 : 0;
      rivals_found += r.rivals_found;
    }
    EXPECT_EQ(arrivals, check ? 0 : 3) << "check " << check;
    if (check) {
      EXPECT_GT(rivals_found, 3);  // it reached the goal, or its mirror, and was held back
    }
  }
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
