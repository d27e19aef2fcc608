#include "daemon/planning/path_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "tests/support/validate_message.hpp"

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<PathPoint> straight_east(double length_m, double step_m = 0.1) {
  std::vector<PathPoint> p;
  for (double x = 0.0; x <= length_m + 1e-9; x += step_m) p.push_back({x, 0.0});
  return p;
}

// An L: east 3 m, then north 3 m.
std::vector<PathPoint> l_path() {
  std::vector<PathPoint> p;
  for (int i = 0; i <= 30; ++i) p.push_back({0.1 * i, 0.0});
  for (int i = 1; i <= 30; ++i) p.push_back({3.0, 0.1 * i});
  return p;
}

double path_distance(const std::vector<PathPoint>& path, double x, double y) {
  double best = 1e300;
  for (const PathPoint& q : path) best = std::min(best, std::hypot(q.x_m - x, q.y_m - y));
  return best;
}

// Drives a unicycle with the tracker at 20 Hz; returns the largest distance from the path and
// whether the robot ended within `tol` of the path's end.
struct Drive {
  double max_off_m = 0.0;
  bool reached = false;
  int steps = 0;
};
Drive drive(const std::vector<PathPoint>& path, TrackerPose pose, const PathTrackerParams& p, double tol = 0.1) {
  Drive d;
  const double dt = 0.05;
  double v = 0.0;
  for (d.steps = 0; d.steps < 2000; ++d.steps) {
    const TrackerOutput o = track_path(path, pose, p, v);
    v = o.linear_mps;
    pose.x_m += v * std::cos(pose.yaw_rad) * dt;
    pose.y_m += v * std::sin(pose.yaw_rad) * dt;
    pose.yaw_rad += o.angular_radps * dt;
    d.max_off_m = std::max(d.max_off_m, path_distance(path, pose.x_m, pose.y_m));
    if (std::hypot(pose.x_m - path.back().x_m, pose.y_m - path.back().y_m) < tol) {
      d.reached = true;
      break;
    }
  }
  return d;
}

TEST(PathTracker, BothLawsFollowAnLPathToItsEnd) {
  for (const auto kind : {TrackerKind::kThesis, TrackerKind::kRegulatedPurePursuit}) {
    PathTrackerParams p;
    p.kind = kind;
    const Drive d = drive(l_path(), {0.0, 0.0, 0.0}, p);
    EXPECT_TRUE(d.reached) << tracker_kind_name(kind);
    EXPECT_LT(d.max_off_m, 0.35) << tracker_kind_name(kind);
  }
}

TEST(PathTracker, RppRotatesInPlaceWhenThePathIsBehind) {
  PathTrackerParams p;
  const TrackerOutput o = track_path(straight_east(3.0), {0.0, 0.0, kPi}, p);  // facing west
  EXPECT_TRUE(o.rotating_to_heading);
  EXPECT_EQ(o.linear_mps, 0.0);
  EXPECT_NEAR(std::abs(o.angular_radps), p.rotate_to_heading_radps, 1e-12);
  // Slightly off: no rotation in place, a gentle arc back.
  const TrackerOutput a = track_path(straight_east(3.0), {0.0, 0.1, 0.0}, p);
  EXPECT_FALSE(a.rotating_to_heading);
  EXPECT_GT(a.linear_mps, 0.0);
  EXPECT_LT(a.angular_radps, 0.0);  // right turn, towards y = 0
}

TEST(PathTracker, RppSlowsOnTightCurvesNearObstaclesAndOnTheApproach) {
  PathTrackerParams p;
  const auto path = straight_east(3.0);
  const double cruise = track_path(path, {0.0, 0.0, 0.0}, p).linear_mps;
  EXPECT_NEAR(cruise, p.max_linear_mps, 1e-9);
  // Near an obstacle.
  EXPECT_LT(track_path(path, {0.0, 0.0, 0.0}, p, 0.0, 0.3).linear_mps, cruise);
  // On the approach.
  const TrackerOutput end = track_path(path, {2.8, 0.0, 0.0}, p);
  EXPECT_LT(end.linear_mps, cruise);
  EXPECT_GE(end.linear_mps, p.min_approach_linear_mps);
  // A tight curve: the carrot 0.3 m to the side at 0.6 m, a 0.6 m radius.
  const TrackerOutput curve = track_path(path, {0.0, 0.3, 0.0}, p);
  EXPECT_FALSE(curve.rotating_to_heading);
  EXPECT_NEAR(curve.linear_mps, cruise * 0.6 / p.regulated_min_radius_m, 0.01);
}

TEST(PathTracker, ThesisLookaheadGrowsFromTwentyCentimetres) {
  PathTrackerParams p;
  p.kind = TrackerKind::kThesis;
  // On the path: 1.1 is dropped (within 0.15 m), 1.2 is the last point within 0.2 m.
  const TrackerOutput on = track_path(straight_east(3.0), {1.02, 0.0, 0.0}, p);
  EXPECT_NEAR(on.lookahead.x_m, 1.2, 1e-9);
  EXPECT_NEAR(on.linear_mps, p.max_linear_mps, 1e-9);  // aligned: full speed (clamped)
  // 0.5 m off the path: the radius grows until it reaches it (0.2 x 1.25^5 = 0.61 m).
  const TrackerOutput off = track_path(straight_east(3.0), {1.0, 0.5, 0.0}, p);
  EXPECT_LT(off.lookahead_m, 0.2 * std::pow(1.25, 5) + 1e-9);
  EXPECT_GT(off.lookahead_m, 0.5);
  EXPECT_LT(off.angular_radps, 0.0);
  // Facing away: v is (1 - |beta / pi|)^5, almost nothing.
  const TrackerOutput away = track_path(straight_east(3.0), {1.0, 0.0, kPi - 0.1}, p);
  EXPECT_LT(away.linear_mps, 0.01);
}

TEST(PathTracker, AnEmptyPathOrANonFiniteInputStops) {
  PathTrackerParams p;
  const std::vector<PathPoint> none;
  TrackerOutput o = track_path(none, {0.0, 0.0, 0.0}, p);
  EXPECT_EQ(o.linear_mps, 0.0);
  EXPECT_EQ(o.angular_radps, 0.0);
  o = track_path(straight_east(1.0), {std::nan(""), 0.0, 0.0}, p);
  EXPECT_EQ(o.linear_mps, 0.0);
  std::vector<PathPoint> bad = straight_east(1.0);
  bad[3].y_m = INFINITY;
  o = track_path(bad, {0.0, 0.0, 0.0}, p);
  EXPECT_EQ(o.linear_mps, 0.0);
  EXPECT_EQ(o.angular_radps, 0.0);
}

TEST(PathTracker, ValidateNamesTheBadField) {
  const auto msg = [](auto change) { return cmn::testing::validate_message<PathTrackerParams>(change); };
  EXPECT_NE(msg([](auto& p) { p.max_linear_mps = 0.0; }).find("max_linear_mps"), std::string::npos);
  EXPECT_NE(msg([](auto& p) { p.thesis_lookahead_growth = 1.0; }).find("growth"), std::string::npos);
  EXPECT_NE(msg([](auto& p) { p.max_lookahead_m = 0.1; }).find("max_lookahead_m"), std::string::npos);
  EXPECT_NE(msg([](auto& p) { p.rotate_to_heading_min_angle_rad = 4.0; }).find("rotate_to_heading"), std::string::npos);
  EXPECT_EQ(msg([](auto&) {}), "accepted");
}

}  // namespace
}  // namespace cmn
