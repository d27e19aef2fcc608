#include "hal/sim/world_sim.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr double kRes = 0.05;
constexpr double kRoomW = 4.0;
constexpr double kRoomH = 3.0;
constexpr double kPi = std::numbers::pi;

// A free rectangle of room_w x room_h metres spanning world [0, room_w] x [0, room_h], walled by
// one occupied pixel on every side.
WorldMap room(double room_w = kRoomW, double room_h = kRoomH) {
  WorldMap w;
  w.meta.resolution_m = kRes;
  w.meta.origin = Eigen::Vector3d(-kRes, -kRes, 0.0);
  w.width = static_cast<int>(std::lround(room_w / kRes)) + 2;
  w.height = static_cast<int>(std::lround(room_h / kRes)) + 2;
  w.cells.assign(static_cast<std::size_t>(w.width * w.height), Cell::kOccupied);
  for (int row = 1; row < w.height - 1; ++row) {
    for (int col = 1; col < w.width - 1; ++col) {
      w.cells[static_cast<std::size_t>(row * w.width + col)] = Cell::kFree;
    }
  }
  return w;
}

// Marks the pixels of the world box [x0, x1] x [y0, y1] (pixel centres inside) as `value`.
void paint(WorldMap& w, double x0, double y0, double x1, double y1, Cell value) {
  for (int row = 0; row < w.height; ++row) {
    for (int col = 0; col < w.width; ++col) {
      const Eigen::Vector2d xy = w.world_of({col + 0.5, row + 0.5});
      if (xy.x() >= x0 && xy.x() <= x1 && xy.y() >= y0 && xy.y() <= y1) {
        w.cells[static_cast<std::size_t>(row * w.width + col)] = value;
      }
    }
  }
}

SimParams noise_free() {
  SimParams p;
  p.lidar.range_noise_sigma_m = 0.0;
  p.lidar.dropout_probability = 0.0;
  p.noise.forward_fraction_sigma = 0.0;
  p.noise.pivot_sigma_rad = 0.0;
  p.noise.yaw_drift_sigma_rad_per_m = 0.0;
  return p;
}

// Distance from (x, y) along world angle a to the walls of the room.
double room_range(double x, double y, double a) {
  const double c = std::cos(a), s = std::sin(a);
  double t = std::numeric_limits<double>::infinity();
  if (c > 1e-12) t = std::min(t, (kRoomW - x) / c);
  if (c < -1e-12) t = std::min(t, -x / c);
  if (s > 1e-12) t = std::min(t, (kRoomH - y) / s);
  if (s < -1e-12) t = std::min(t, -y / s);
  return t;
}

Scan scan_at(WorldSim& sim, const Pose2& pose) {
  sim.set_pose(pose);
  Scan s;
  sim.scan(s);
  return s;
}

std::size_t beam_at_deg(const Scan& s, double deg) {
  return static_cast<std::size_t>(std::lround(deg / 360.0 * static_cast<double>(s.size())));
}

TEST(WorldSim, NoiseFreeRangesMatchTheRoomForEveryBeam) {
  WorldSim sim(room(), noise_free(), 1);
  for (const double yaw_deg : {0.0, 30.0, 90.0}) {
    const Pose2 pose(1.3, 1.1, yaw_deg * kPi / 180.0);
    const Scan s = scan_at(sim, pose);
    ASSERT_EQ(s.size(), 360u);
    for (std::size_t b = 0; b < s.size(); ++b) {
      const double expected = room_range(pose.x(), pose.y(), pose.yaw_rad + s.angles_rad[b]);
      EXPECT_NEAR(s.ranges_m[b], expected, kRes) << "yaw " << yaw_deg << " beam " << b;
      // Walls lie on pixel edges, so the traversal is exact up to float rounding.
      EXPECT_NEAR(s.ranges_m[b], expected, 1e-4) << "yaw " << yaw_deg << " beam " << b;
    }
  }
}

TEST(WorldSim, BeamsStartForwardAndTurnCounterClockwise) {
  WorldSim sim(room(), noise_free(), 1);
  Scan s = scan_at(sim, Pose2(1.0, 0.5, 0.0));
  ASSERT_EQ(s.size(), 360u);
  for (std::size_t b = 0; b < s.size(); ++b) {
    EXPECT_FLOAT_EQ(s.angles_rad[b], static_cast<float>(2.0 * kPi * static_cast<double>(b) / 360.0));
  }
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 0)], 3.0, 1e-4);    // ahead: east wall
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 90)], 2.5, 1e-4);   // left: north wall
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 180)], 1.0, 1e-4);  // behind: west wall
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 270)], 0.5, 1e-4);  // right: south wall

  s = scan_at(sim, Pose2(1.0, 0.5, kPi / 2.0));  // facing north: the west wall is on the left
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 0)], 2.5, 1e-4);
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 90)], 1.0, 1e-4);
}

TEST(WorldSim, RotatedMapOriginIsHonoured) {
  WorldMap w = room();
  // The image turned by 90 degrees: its x axis is the world's +y, so the room spans
  // world x in [-3, 0] and y in [0, 4] with the origin corner at (0.05, -0.05).
  w.meta.origin = Eigen::Vector3d(kRes, -kRes, kPi / 2.0);
  WorldSim sim(w, noise_free(), 1);
  const Scan s = scan_at(sim, Pose2(-1.0, 1.0, 0.0));  // facing world east
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 0)], 1.0, 1e-4);
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 90)], 3.0, 1e-4);
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 180)], 2.0, 1e-4);
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 270)], 1.0, 1e-4);
  EXPECT_TRUE(sim.fits(-1.0, 1.0));
  EXPECT_FALSE(sim.fits(-0.1, 1.0));
}

TEST(WorldSim, BeyondRangeMaxIsInfinity) {
  SimParams p = noise_free();
  p.lidar.range_max_m = 2.0f;
  WorldSim sim(room(), p, 1);
  const Pose2 pose(1.3, 1.1, 0.0);
  const Scan s = scan_at(sim, pose);
  EXPECT_EQ(s.range_max_m, 2.0f);
  int cut = 0;
  for (std::size_t b = 0; b < s.size(); ++b) {
    const double expected = room_range(pose.x(), pose.y(), s.angles_rad[b]);
    if (expected > 2.0 + 1e-3) {
      EXPECT_TRUE(std::isinf(s.ranges_m[b]) && s.ranges_m[b] > 0) << b;
      ++cut;
    } else if (expected < 2.0 - 1e-3) {
      EXPECT_NEAR(s.ranges_m[b], expected, 1e-4) << b;
    }
  }
  EXPECT_GT(cut, 100);
}

TEST(WorldSim, DropoutsAreNanAtTheGivenRate) {
  SimParams p = noise_free();
  p.lidar.dropout_probability = 0.3;
  WorldSim sim(room(), p, 7);
  sim.set_pose(Pose2(2.0, 1.5, 0.0));
  Scan s;
  int dropped = 0, total = 0;
  for (int k = 0; k < 100; ++k) {
    sim.scan(s);
    for (const float r : s.ranges_m) {
      ++total;
      if (std::isnan(r)) ++dropped;
      else EXPECT_TRUE(std::isfinite(r) && r > 0.5f);
    }
  }
  // 36,000 beams: the binomial sigma of the rate is 0.0024.
  EXPECT_NEAR(static_cast<double>(dropped) / total, 0.3, 0.012);
}

TEST(WorldSim, NoisyRangesHaveTheGivenSigma) {
  SimParams p = noise_free();
  p.lidar.range_noise_sigma_m = 0.02;
  WorldSim sim(room(), p, 3);
  sim.set_pose(Pose2(1.0, 0.5, 0.0));
  Scan s;
  double sum = 0.0, sum2 = 0.0;
  constexpr int kScans = 2000;
  for (int k = 0; k < kScans; ++k) {
    sim.scan(s);
    const double e = s.ranges_m[0] - 3.0;
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / kScans;
  EXPECT_NEAR(mean, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sum2 / kScans - mean * mean), 0.02, 0.0015);
}

// A 0.2 m square pillar centred on (cx, cy).
void pillar(WorldMap& w, double cx, double cy) {
  paint(w, cx - 0.1, cy - 0.1, cx + 0.1, cy + 0.1, Cell::kOccupied);
}

TEST(WorldSim, InvisibleObstaclesAreNotSeenButBlockTheRobot) {
  WorldMap w = room();
  pillar(w, 3.0, 1.5);
  SimParams p = noise_free();
  p.invisible_max_area_m2 = 0.1;  // the pillar (0.04 m2) but not the walls (0.7 m2)
  p.invisible_fraction = 0.0;
  WorldSim seen(w, p, 1);
  EXPECT_NEAR(scan_at(seen, Pose2(1.0, 1.5, 0.0)).ranges_m[0], 1.9, 1e-4);

  p.invisible_fraction = 1.0;
  WorldSim hidden(w, p, 1);
  const Scan s = scan_at(hidden, Pose2(1.0, 1.5, 0.0));
  EXPECT_NEAR(s.ranges_m[0], 3.0, 1e-4);                   // through the pillar to the wall
  EXPECT_NEAR(s.ranges_m[beam_at_deg(s, 90)], 1.5, 1e-4);  // walls stay visible
  EXPECT_FALSE(hidden.fits(3.0, 1.5));
  EXPECT_DOUBLE_EQ(hidden.clearance_m(3.0, 1.5), 0.0);

  const MoveResult m = hidden.forward(2.0);
  EXPECT_TRUE(m.collided);
  const double stop_x = 2.9 - p.robot_radius_m;  // the pillar's west face, less the radius
  EXPECT_LE(hidden.pose().x(), stop_x + 1e-9);
  EXPECT_GE(hidden.pose().x(), stop_x - 0.0101);
  EXPECT_TRUE(hidden.fits(hidden.pose().x(), hidden.pose().y()));
}

TEST(WorldSim, InvisibleFractionHidesThatShareOfSmallObstacles) {
  WorldMap w = room();
  const std::vector<Eigen::Vector2d> pillars = {{3.2, 1.5}, {0.8, 1.5}, {2.0, 2.5}, {2.0, 0.5}};
  for (const Eigen::Vector2d& c : pillars) pillar(w, c.x(), c.y());
  SimParams p = noise_free();
  p.invisible_max_area_m2 = 0.1;
  p.invisible_fraction = 0.5;
  std::vector<std::vector<bool>> patterns;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    WorldSim sim(w, p, seed);
    const Scan s = scan_at(sim, Pose2(2.0, 1.5, 0.0));
    std::vector<bool> seen;
    for (const double deg : {0.0, 180.0, 90.0, 270.0}) {
      seen.push_back(s.ranges_m[beam_at_deg(s, deg)] < 1.2f);  // pillar at 0.9, wall at >= 1.5
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), true), 2) << "seed " << seed;
    patterns.push_back(seen);
  }
  EXPECT_NE(std::count(patterns.begin(), patterns.end(), patterns.front()), 8)
      << "the choice should depend on the seed";
}

TEST(WorldSim, ForwardStopsBeforeTheWallAndStillFits) {
  const SimParams p = noise_free();
  WorldSim sim(room(), p, 1);
  sim.set_pose(Pose2(1.0, 1.5, 0.0));
  const MoveResult m = sim.forward(5.0);
  EXPECT_TRUE(m.collided);
  const double stop_x = kRoomW - p.robot_radius_m;
  EXPECT_LE(sim.pose().x(), stop_x + 1e-9);
  EXPECT_GE(sim.pose().x(), stop_x - 0.0101);
  EXPECT_NEAR(sim.pose().y(), 1.5, 1e-12);
  EXPECT_NEAR(m.distance_m, sim.pose().x() - 1.0, 1e-9);
  EXPECT_TRUE(sim.fits(sim.pose().x(), sim.pose().y()));

  const MoveResult again = sim.forward(0.1);  // pressed against the wall
  EXPECT_TRUE(again.collided);
  EXPECT_LT(again.distance_m, 0.0101);
}

TEST(WorldSim, NoiseFreeForwardMovesExactly) {
  WorldSim sim(room(), noise_free(), 1);
  sim.set_pose(Pose2(1.0, 1.0, kPi / 6.0));
  const MoveResult m = sim.forward(0.4);
  EXPECT_FALSE(m.collided);
  EXPECT_NEAR(m.distance_m, 0.4, 1e-12);
  EXPECT_NEAR(sim.pose().x(), 1.0 + 0.4 * std::cos(kPi / 6.0), 1e-9);
  EXPECT_NEAR(sim.pose().y(), 1.0 + 0.4 * std::sin(kPi / 6.0), 1e-9);
  EXPECT_DOUBLE_EQ(sim.pose().yaw_rad, kPi / 6.0);

  const MoveResult back = sim.forward(-0.4);
  EXPECT_NEAR(back.distance_m, -0.4, 1e-12);
  EXPECT_NEAR(sim.pose().x(), 1.0, 1e-9);
  EXPECT_NEAR(sim.pose().y(), 1.0, 1e-9);
}

TEST(WorldSim, ForwardFromAPoseThatDoesNotFitStaysPut) {
  WorldSim sim(room(), noise_free(), 1);
  sim.set_pose(Pose2(0.05, 1.5, 0.0));
  const MoveResult m = sim.forward(0.4);
  EXPECT_TRUE(m.collided);
  EXPECT_EQ(m.distance_m, 0.0);
  EXPECT_EQ(sim.pose().x(), 0.05);
  EXPECT_EQ(sim.forward(std::numeric_limits<double>::quiet_NaN()).distance_m, 0.0);
}

TEST(WorldSim, PivotNoiseHasZeroMeanAndTheGivenSigma) {
  SimParams p = noise_free();
  p.noise.pivot_sigma_rad = 0.05;
  WorldSim sim(room(), p, 11);
  constexpr int kDraws = 4000;
  double sum = 0.0, sum2 = 0.0;
  for (int k = 0; k < kDraws; ++k) {
    sim.set_pose(Pose2(2.0, 1.5, 0.0));
    sim.pivot(kPi / 2.0);
    const double e = sim.pose().yaw_rad - kPi / 2.0;
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / kDraws;
  EXPECT_NEAR(mean, 0.0, 4.0 * 0.05 / std::sqrt(kDraws));
  EXPECT_NEAR(std::sqrt(sum2 / kDraws - mean * mean), 0.05, 0.0025);
  EXPECT_EQ(sim.pose().x(), 2.0);  // a pivot does not move the centre
}

TEST(WorldSim, PivotNoiseScalesWithTheAngle) {
  SimParams p = noise_free();
  p.noise.pivot_sigma_rad = 0.05;
  WorldSim sim(room(), p, 12);
  constexpr int kDraws = 4000;
  for (const double angle : {kPi, kPi / 8.0, -kPi / 8.0}) {
    double sum2 = 0.0;
    for (int k = 0; k < kDraws; ++k) {
      sim.set_pose(Pose2(2.0, 1.5, 0.0));
      sim.pivot(angle);
      const double e = wrap_angle_rad(sim.pose().yaw_rad - angle);
      sum2 += e * e;
    }
    const double expected = 0.05 * std::abs(angle) / (kPi / 2.0);
    EXPECT_NEAR(std::sqrt(sum2 / kDraws), expected, 0.05 * expected) << angle;
  }
  sim.set_pose(Pose2(2.0, 1.5, 0.3));
  sim.pivot(0.0);
  EXPECT_NEAR(sim.pose().yaw_rad, 0.3, 1e-15);  // no turn, no error
}

TEST(WorldSim, NoisyForwardStatistics) {
  SimParams p = noise_free();
  p.noise.forward_fraction_sigma = 0.05;
  p.noise.yaw_drift_sigma_rad_per_m = 0.02;
  WorldSim sim(room(), p, 5);
  constexpr int kDraws = 2000;
  double sum = 0.0, sum2 = 0.0, yaw2 = 0.0;
  for (int k = 0; k < kDraws; ++k) {
    sim.set_pose(Pose2(1.0, 1.5, 0.0));
    const MoveResult m = sim.forward(1.0);
    ASSERT_FALSE(m.collided);
    sum += m.distance_m;
    sum2 += m.distance_m * m.distance_m;
    yaw2 += sim.pose().yaw_rad * sim.pose().yaw_rad;
  }
  const double mean = sum / kDraws;
  EXPECT_NEAR(mean, 1.0, 0.005);
  EXPECT_NEAR(std::sqrt(sum2 / kDraws - mean * mean), 0.05, 0.004);
  EXPECT_NEAR(std::sqrt(yaw2 / kDraws), 0.02, 0.0015);  // sigma x sqrt(1 m)
}

std::vector<std::uint32_t> bits(const Scan& s) {
  std::vector<std::uint32_t> out;
  for (const float r : s.ranges_m) out.push_back(std::bit_cast<std::uint32_t>(r));
  return out;
}

// A fixed script of actions and scans; returns every scan's bits and the final pose.
std::vector<std::uint32_t> run_script(std::uint64_t seed, Pose2* final_pose) {
  WorldMap w = room();
  pillar(w, 3.0, 1.5);
  pillar(w, 1.0, 2.5);
  SimParams p;  // default noise
  p.lidar.dropout_probability = 0.05;
  p.invisible_fraction = 0.5;
  p.invisible_max_area_m2 = 0.1;
  WorldSim sim(w, p, seed);
  sim.set_pose(sim.sample_free_pose(sim.rng()));
  std::vector<std::uint32_t> out;
  Scan s;
  for (int k = 0; k < 10; ++k) {
    sim.scan(s);
    const std::vector<std::uint32_t> b = bits(s);
    out.insert(out.end(), b.begin(), b.end());
    sim.forward(0.4);
    sim.pivot(k % 2 == 0 ? kPi / 2.0 : -kPi / 2.0);
  }
  *final_pose = sim.pose();
  return out;
}

TEST(WorldSim, SameSeedGivesBitIdenticalRuns) {
  Pose2 a, b, c;
  const std::vector<std::uint32_t> first = run_script(42, &a);
  const std::vector<std::uint32_t> second = run_script(42, &b);
  const std::vector<std::uint32_t> other = run_script(43, &c);
  EXPECT_EQ(first, second);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a.x()), std::bit_cast<std::uint64_t>(b.x()));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a.y()), std::bit_cast<std::uint64_t>(b.y()));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a.yaw_rad), std::bit_cast<std::uint64_t>(b.yaw_rad));
  EXPECT_NE(first, other);
  EXPECT_NE(a.x(), c.x());
}

TEST(WorldSim, ScanStampCountsScans) {
  WorldSim sim(room(), noise_free(), 1);
  sim.set_pose(Pose2(2.0, 1.5, 0.0));
  Scan s;
  sim.scan(s);
  EXPECT_DOUBLE_EQ(s.stamp_s, 0.0);
  sim.scan(s);
  sim.scan(s);
  EXPECT_DOUBLE_EQ(s.stamp_s, 0.2);
}

TEST(WorldSim, ClearanceIsTheDistanceToTheNearestWall) {
  const SimParams p = noise_free();
  WorldSim sim(room(), p, 1);
  EXPECT_NEAR(sim.clearance_m(0.025, 1.525), 0.025, 1e-6);  // pixel next to the west wall
  EXPECT_NEAR(sim.clearance_m(0.525, 1.525), 0.525, 1e-6);
  EXPECT_NEAR(sim.clearance_m(2.025, 1.525), 1.475, 1e-6);  // nearest: the north wall at y = 3
  EXPECT_NEAR(sim.clearance_m(0.225, 0.275), 0.225, 1e-6);
  EXPECT_EQ(sim.clearance_m(-0.02, 1.5), 0.0);  // inside the wall
  EXPECT_EQ(sim.clearance_m(-1.0, 1.5), 0.0);   // outside the image
  EXPECT_EQ(sim.clearance_m(std::nan(""), 1.5), 0.0);
}

TEST(WorldSim, FitsIsExactAtTheWalls) {
  const SimParams p = noise_free();
  const double r = p.robot_radius_m;
  WorldSim sim(room(), p, 1);
  EXPECT_TRUE(sim.fits(r, 1.5));  // touching the west wall
  EXPECT_FALSE(sim.fits(r - 1e-4, 1.5));
  EXPECT_TRUE(sim.fits(kRoomW - r, kRoomH - r));  // in the corner, touching both walls
  EXPECT_FALSE(sim.fits(kRoomW - r + 1e-4, kRoomH - r));
  EXPECT_FALSE(sim.fits(-5.0, 1.5));
  EXPECT_FALSE(sim.fits(std::nan(""), 1.5));

  // A single occupied pixel: the disc is blocked by the pixel's nearest corner, not its centre.
  WorldMap w = room();
  paint(w, 2.0, 1.5, 2.05, 1.55, Cell::kOccupied);  // the pixel [2, 2.05] x [1.5, 1.55]
  WorldSim dot(w, p, 1);
  const double d = r / std::sqrt(2.0);
  EXPECT_TRUE(dot.fits(2.05 + d + 1e-4, 1.55 + d + 1e-4));
  EXPECT_FALSE(dot.fits(2.05 + d - 1e-4, 1.55 + d - 1e-4));
}

TEST(WorldSim, UnknownPixelsAreObstacles) {
  WorldMap w = room();
  paint(w, 2.0, 0.0, 4.0, 3.0, Cell::kUnknown);  // the east half
  WorldSim sim(w, noise_free(), 1);
  EXPECT_NEAR(scan_at(sim, Pose2(1.0, 1.5, 0.0)).ranges_m[0], 1.0, 1e-4);
  EXPECT_FALSE(sim.fits(3.0, 1.5));
}

TEST(WorldSim, SampledPosesFitAndCoverTheRoom) {
  WorldSim sim(room(), SimParams{}, 1);
  std::mt19937_64 rng(9);
  double sum_x = 0.0, sum_y = 0.0, min_yaw = 10.0, max_yaw = -10.0;
  constexpr int kDraws = 2000;
  for (int k = 0; k < kDraws; ++k) {
    const Pose2 pose = sim.sample_free_pose(rng);
    ASSERT_TRUE(sim.fits(pose.x(), pose.y()));
    sum_x += pose.x();
    sum_y += pose.y();
    min_yaw = std::min(min_yaw, pose.yaw_rad);
    max_yaw = std::max(max_yaw, pose.yaw_rad);
  }
  EXPECT_NEAR(sum_x / kDraws, kRoomW / 2.0, 0.05);
  EXPECT_NEAR(sum_y / kDraws, kRoomH / 2.0, 0.05);
  EXPECT_LT(min_yaw, -3.0);
  EXPECT_GT(max_yaw, 3.0);
}

TEST(WorldSim, FittingPointsInABox) {
  const SimParams p = noise_free();
  WorldSim sim(room(), p, 1);
  // Pixel centres in [0, 1] x [0, 1] are at 0.025 + 0.05 k; those at least r = 0.18 from the walls
  // are k = 4..19 in both axes.
  const std::vector<Eigen::Vector2d> pts = sim.fitting_points_in({0.0, 0.0}, {1.0, 1.0});
  EXPECT_EQ(pts.size(), 16u * 16u);
  for (const Eigen::Vector2d& q : pts) {
    EXPECT_TRUE(sim.fits(q.x(), q.y()));
    EXPECT_GE(q.x(), 0.18);
    EXPECT_LE(q.x(), 1.0);
  }
  EXPECT_TRUE(sim.fitting_points_in({-2.0, -2.0}, {0.1, 0.1}).empty());
  EXPECT_TRUE(sim.fitting_points_in({1.0, 1.0}, {0.0, 0.0}).empty());
}

TEST(WorldSim, BadParamsThrowNamingTheKey) {
  struct Case {
    std::string key;
    std::function<void(SimParams&)> spoil;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"robot_radius_m", [](SimParams& p) { p.robot_radius_m = 0.0; }},
      {"robot_radius_m", [nan](SimParams& p) { p.robot_radius_m = nan; }},
      {"lidar.beams", [](SimParams& p) { p.lidar.beams = 3; }},
      {"lidar.range_min_m", [](SimParams& p) { p.lidar.range_min_m = -0.1f; }},
      {"lidar.range_max_m", [](SimParams& p) { p.lidar.range_max_m = 0.05f; }},
      {"lidar.range_max_m",
       [](SimParams& p) { p.lidar.range_max_m = std::numeric_limits<float>::infinity(); }},
      {"lidar.range_noise_sigma_m", [](SimParams& p) { p.lidar.range_noise_sigma_m = -1.0; }},
      {"lidar.dropout_probability", [](SimParams& p) { p.lidar.dropout_probability = 1.5; }},
      {"lidar.dropout_probability", [nan](SimParams& p) { p.lidar.dropout_probability = nan; }},
      {"noise.forward_fraction_sigma", [](SimParams& p) { p.noise.forward_fraction_sigma = -0.1; }},
      {"noise.pivot_sigma_rad", [](SimParams& p) { p.noise.pivot_sigma_rad = -0.1; }},
      {"noise.yaw_drift_sigma_rad_per_m",
       [](SimParams& p) { p.noise.yaw_drift_sigma_rad_per_m = -0.1; }},
      {"invisible_fraction", [](SimParams& p) { p.invisible_fraction = -0.5; }},
      {"invisible_max_area_m2", [](SimParams& p) { p.invisible_max_area_m2 = -1.0; }},
  };
  for (const Case& c : cases) {
    SimParams p;
    c.spoil(p);
    try {
      WorldSim sim(room(), p, 1);
      ADD_FAILURE() << "no throw for " << c.key;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(c.key));
    }
  }
}

TEST(WorldSim, BadWorldsThrow) {
  WorldMap empty;
  EXPECT_THROW(WorldSim(empty, SimParams{}, 1), std::invalid_argument);
  WorldMap short_cells = room();
  short_cells.cells.pop_back();
  EXPECT_THROW(WorldSim(short_cells, SimParams{}, 1), std::invalid_argument);
  WorldMap no_resolution = room();
  no_resolution.meta.resolution_m = 0.0;
  EXPECT_THROW(WorldSim(no_resolution, SimParams{}, 1), std::invalid_argument);
}

TEST(WorldSim, AWorldWithNoRoomThrows) {
  SimParams p;
  p.robot_radius_m = 0.18;
  try {
    WorldSim sim(room(0.35, 3.0), p, 1);  // 0.35 m wide: a 0.36 m disc does not fit
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("the world has no room for a robot of radius 0.18 m"));
  }
  // 0.4 m wide has room only between pixel centres (x in [0.18, 0.22]); the check needs a centre.
  EXPECT_THROW(WorldSim(room(0.4, 3.0), p, 1), std::invalid_argument);
  EXPECT_NO_THROW(WorldSim(room(0.45, 3.0), p, 1));  // the centre at x = 0.225 fits
}

fs::path small_house_yaml() {
  const fs::path shared = fs::path(CMN_SHARED_MAPS) / "aws_small_house/map.yaml";
  if (fs::exists(shared)) return shared;
  return fs::path(CMN_SOURCE_DIR) / "configs/maps/aws_small_house.yaml";
}

TEST(WorldSim, SmallHouseSmoke) {
  const fs::path yaml = small_house_yaml();
  if (!fs::exists(yaml)) GTEST_SKIP() << "no aws_small_house map";
  const WorldMap world = load_world_map(yaml);
  SimParams p;
  p.invisible_fraction = 0.3;
  WorldSim sim(world, p, 2024);
  std::mt19937_64 rng(5);
  Scan s;
  for (int k = 0; k < 100; ++k) {
    const Pose2 pose = sim.sample_free_pose(rng);
    ASSERT_TRUE(sim.fits(pose.x(), pose.y()));
    sim.set_pose(pose);
    sim.scan(s);
    ASSERT_EQ(s.size(), 360u);
    int returns = 0;
    for (const float r : s.ranges_m) {
      ASSERT_FALSE(std::isnan(r));
      ASSERT_TRUE(std::isfinite(r) || (std::isinf(r) && r > 0.0f));
      if (std::isfinite(r) && r >= s.range_min_m && r <= s.range_max_m) ++returns;
    }
    EXPECT_GE(returns, 180) << "pose " << pose.x() << ", " << pose.y();
  }
}

}  // namespace
}  // namespace cmn
