#include "estimators/wall_direction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

struct Vec {
  double x, y;
};
using Polygon = std::vector<Vec>;  // closed: the last vertex joins the first

// Distance from `o` along unit direction `d` to the nearest polygon edge; inf if none.
double ray_cast(const Polygon& poly, Vec o, Vec d) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec a = poly[i], b = poly[(i + 1) % poly.size()];
    const Vec e{b.x - a.x, b.y - a.y};
    const double denom = d.x * e.y - d.y * e.x;
    if (std::abs(denom) < 1e-12) continue;
    const Vec ao{a.x - o.x, a.y - o.y};
    const double t = (ao.x * e.y - ao.y * e.x) / denom;  // along the ray
    const double u = (ao.x * d.y - ao.y * d.x) / denom;  // along the edge
    if (t > 1e-9 && u >= 0.0 && u <= 1.0) best = std::min(best, t);
  }
  return best;
}

// A LiDAR at pose (x, y, yaw) in the world: `beams` over the full circle, Gaussian range noise,
// each beam dropped (NaN) with probability `drop`.
struct Sensor {
  int beams = 360;
  double noise_m = 0.02;
  double drop = 0.1;
};

Scan scan_polygon(const Polygon& room, Vec pos, double yaw, const Sensor& s, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, s.noise_m);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scan scan;
  for (int i = 0; i < s.beams; ++i) {
    const double a = -kPi + 2.0 * kPi * i / s.beams;
    const double r = ray_cast(room, pos, {std::cos(yaw + a), std::sin(yaw + a)});
    const bool dropped = unit(rng) < s.drop || !std::isfinite(r);
    scan.angles_rad.push_back(static_cast<float>(a));
    scan.ranges_m.push_back(dropped ? std::numeric_limits<float>::quiet_NaN()
                                    : static_cast<float>(r + noise(rng)));
  }
  return scan;
}

// Error modulo 90 degrees between an estimate and the truth.
double folded_error_rad(double estimate, double truth) {
  return std::abs(std::remainder(estimate - truth, 0.5 * kPi));
}

Polygon rectangle(double w, double h) { return {{0, 0}, {w, 0}, {w, h}, {0, h}}; }

TEST(WallDirection, RectangularRoomsFromRandomPosesAndYaws) {
  std::mt19937 rng(424242u);
  std::uniform_real_distribution<double> side(2.0, 9.0), unit(0.0, 1.0), yaw(-kPi, kPi);
  const Sensor sensor;
  int within = 0, answered = 0;
  constexpr int kCases = 200;
  for (int k = 0; k < kCases; ++k) {
    const double w = side(rng), h = side(rng);
    const Vec pos{0.3 + unit(rng) * (w - 0.6), 0.3 + unit(rng) * (h - 0.6)};
    const double robot_yaw = yaw(rng);
    const Scan scan = scan_polygon(rectangle(w, h), pos, robot_yaw, sensor, rng);
    const std::optional<double> est = dominant_wall_direction_rad(scan);
    if (!est) continue;
    ++answered;
    EXPECT_GE(*est, -0.25 * kPi);
    EXPECT_LT(*est, 0.25 * kPi);
    // World walls run along x and y, so in the robot frame they point at -yaw (mod 90 deg).
    within += folded_error_rad(*est, -robot_yaw) <= 2.0 * kDeg ? 1 : 0;
  }
  EXPECT_GE(within, kCases * 95 / 100) << "answered " << answered;
}

TEST(WallDirection, TurningByTheResultAlignsTheRobot) {
  std::mt19937 rng(5u);
  const Polygon room = rectangle(5.0, 4.0);
  const double robot_yaw = 0.3;  // 17 degrees counter-clockwise of the walls
  const std::optional<double> est =
      dominant_wall_direction_rad(scan_polygon(room, {2.0, 1.5}, robot_yaw, {}, rng));
  ASSERT_TRUE(est.has_value());
  EXPECT_NEAR(*est, -0.3, 2.0 * kDeg);
  const Sensor noiseless{360, 0.0, 0.0};
  const std::optional<double> after =
      dominant_wall_direction_rad(scan_polygon(room, {2.0, 1.5}, robot_yaw + *est, noiseless, rng));
  ASSERT_TRUE(after.has_value());
  EXPECT_NEAR(*after, 0.0, 2.0 * kDeg);
}

TEST(WallDirection, LShapedRoom) {
  // 6 m x 6 m with the north-east 3 m x 3 m quarter cut away, turned by 25 degrees in the world.
  const Polygon l_room_axis{{0, 0}, {6, 0}, {6, 3}, {3, 3}, {3, 6}, {0, 6}};
  const double room_turn = 25.0 * kDeg;
  Polygon room;
  for (const Vec& v : l_room_axis)
    room.push_back({v.x * std::cos(room_turn) - v.y * std::sin(room_turn),
                    v.x * std::sin(room_turn) + v.y * std::cos(room_turn)});
  std::mt19937 rng(99u);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  const std::vector<Vec> poses_axis{{1.0, 1.0}, {4.5, 1.5}, {1.5, 4.5}, {2.5, 2.5}, {0.4, 5.6}};
  for (const Vec& p : poses_axis) {
    const Vec pos{p.x * std::cos(room_turn) - p.y * std::sin(room_turn),
                  p.x * std::sin(room_turn) + p.y * std::cos(room_turn)};
    for (int k = 0; k < 10; ++k) {
      const double robot_yaw = yaw(rng);
      const std::optional<double> est =
          dominant_wall_direction_rad(scan_polygon(room, pos, robot_yaw, {}, rng));
      ASSERT_TRUE(est.has_value());
      EXPECT_LE(folded_error_rad(*est, room_turn - robot_yaw), 2.0 * kDeg)
          << "pose " << p.x << "," << p.y << " yaw " << robot_yaw;
    }
  }
}

TEST(WallDirection, EmptyOrAllInvalidScanHasNoDirection) {
  EXPECT_FALSE(dominant_wall_direction_rad(Scan{}).has_value());
  Scan dead;
  for (int i = 0; i < 360; ++i) {
    dead.angles_rad.push_back(static_cast<float>(-kPi + 2.0 * kPi * i / 360));
    dead.ranges_m.push_back(i % 2 ? std::numeric_limits<float>::infinity() : 0.0f);
  }
  EXPECT_FALSE(dominant_wall_direction_rad(dead).has_value());
}

TEST(WallDirection, CircularRoomHasNoDirection) {
  Polygon circle;
  for (int i = 0; i < 720; ++i) {
    const double a = 2.0 * kPi * i / 720;
    circle.push_back({2.5 * std::cos(a), 2.5 * std::sin(a)});
  }
  std::mt19937 rng(3u);
  for (const Vec pos : {Vec{0.0, 0.0}, Vec{1.0, -0.5}, Vec{-1.8, 0.7}}) {
    EXPECT_FALSE(dominant_wall_direction_rad(scan_polygon(circle, pos, 0.4, {}, rng)).has_value())
        << pos.x << "," << pos.y;
  }
}

TEST(WallDirection, AFewReturnsAreNotEnoughSupport) {
  // One short straight stretch: perfectly concentrated but only ~0.3 m of wall.
  std::mt19937 rng(8u);
  Scan scan = scan_polygon(rectangle(4.0, 4.0), {2.0, 2.0}, 0.2, {360, 0.0, 0.0}, rng);
  for (std::size_t i = 0; i < scan.size(); ++i)
    if (i < 180 || i > 188) scan.ranges_m[i] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(dominant_wall_direction_rad(scan).has_value());
  WallDirectionParams lenient;
  lenient.min_support_m = 0.0;
  ASSERT_TRUE(dominant_wall_direction_rad(scan, lenient).has_value());
  EXPECT_NEAR(*dominant_wall_direction_rad(scan, lenient), -0.2, 1.0 * kDeg);
}

}  // namespace
}  // namespace cmn
