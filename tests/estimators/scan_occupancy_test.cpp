#include "estimators/scan_occupancy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;

// A scan of `beams` evenly spaced over the full circle, starting at -pi, with each range given by
// `range_at(angle)` (inf = no return).
Scan full_circle_scan(int beams, const std::function<double(double)>& range_at) {
  Scan s;
  for (int i = 0; i < beams; ++i) {
    const double a = -kPi + 2.0 * kPi * i / beams;
    s.angles_rad.push_back(static_cast<float>(a));
    s.ranges_m.push_back(static_cast<float>(range_at(a)));
  }
  return s;
}

// Range to the infinite line x = d (robot frame) along angle a; inf when the ray points away.
double wall_ahead_at(double d_m, double a) {
  const double c = std::cos(a);
  return c > 1e-9 ? d_m / c : std::numeric_limits<double>::infinity();
}
double wall_left_at(double d_m, double a) {
  const double s = std::sin(a);
  return s > 1e-9 ? d_m / s : std::numeric_limits<double>::infinity();
}

int count_free(const LocalOccupancy& g, const std::function<bool(int, int)>& where) {
  int n = 0;
  for (int r = 0; r < g.size_px(); ++r)
    for (int c = 0; c < g.size_px(); ++c) n += (where(r, c) && g.at(r, c) > 0.5f) ? 1 : 0;
  return n;
}

// Free pixels at least `margin_px` beyond a circle of `radius_px` around the grid centre: what a
// circular wall should hide entirely.
int free_behind_circle(const LocalOccupancy& g, double radius_px, double margin_px) {
  const double half = 0.5 * g.size_px();
  return count_free(g, [&](int r, int c) {
    const double dr = r + 0.5 - half, dc = c + 0.5 - half;
    return std::hypot(dr, dc) > radius_px + margin_px;
  });
}

TEST(ScanOccupancy, WallAheadMarksExactlyThePixelsBehindIt) {
  // The wall sits mid-pixel (x = 0.305 m -> col 94.5), so the hit column is unambiguous.
  const Scan scan = full_circle_scan(3600, [](double a) { return wall_ahead_at(0.305, a); });
  LocalOccupancy g;
  const int used = scan_to_local_occupancy(scan, {}, g);
  EXPECT_GT(used, 0);
  int wrong = 0;
  for (int r = 0; r < g.size_px(); ++r)
    for (int c = 0; c < g.size_px(); ++c) {
      const float expected = c >= 94 ? 0.0f : 1.0f;
      wrong += g.at(r, c) == expected ? 0 : 1;
    }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(count_free(g, [](int, int c) { return c < 64; }), 64 * 128);  // nothing behind
}

TEST(ScanOccupancy, WallOnTheLeftOccupiesTheTopOfTheGrid) {
  // +pi/2 is the robot's left, which is -row: the seed's formula would put it at the bottom.
  const Scan scan = full_circle_scan(3600, [](double a) { return wall_left_at(0.305, a); });
  LocalOccupancy g;
  ASSERT_GT(scan_to_local_occupancy(scan, {}, g), 0);
  EXPECT_EQ(g.at(0, 64), 0.0f);
  EXPECT_EQ(g.at(33, 64), 0.0f);
  EXPECT_EQ(g.at(34, 64), 1.0f);
  EXPECT_EQ(count_free(g, [](int r, int) { return r >= 34; }), (128 - 34) * 128);
  EXPECT_EQ(count_free(g, [](int r, int) { return r <= 33; }), 0);
}

TEST(ScanOccupancy, InvalidAndOutOfReachReturnsAreDropped) {
  Scan scan;
  scan.range_min_m = 0.1f;
  scan.range_max_m = 5.0f;
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // NaN, +inf, 0, below min, above max, negative, and beyond the grid (1.0 m ahead > 0.64 m).
  for (float r : {nan, inf, 0.0f, 0.05f, 6.0f, -0.3f, 1.0f}) {
    scan.angles_rad.push_back(0.0f);
    scan.ranges_m.push_back(r);
  }
  LocalOccupancy g(LocalOccupancyParams{}, 0.0f);  // dirty: everything must be overwritten
  EXPECT_EQ(scan_to_local_occupancy(scan, {}, g), 0);
  EXPECT_EQ(count_free(g, [](int, int) { return true; }), 128 * 128);

  scan.angles_rad.push_back(0.0f);
  scan.ranges_m.push_back(0.5f);
  EXPECT_EQ(scan_to_local_occupancy(scan, {}, g), 1);
  EXPECT_EQ(g.at(64, 114), 0.0f);  // y = 0 is the top edge of row 64
  EXPECT_EQ(g.at(64, 127), 0.0f);
  EXPECT_EQ(g.at(64, 113), 1.0f);
}

TEST(ScanOccupancy, ReachIsTheGridNotAFixedRange) {
  Scan scan;
  scan.range_max_m = std::numeric_limits<float>::infinity();  // a driver that does not clip
  scan.angles_rad = {0.0f, static_cast<float>(kPi / 4), static_cast<float>(kPi / 4)};
  scan.ranges_m = {1e30f, 0.85f, 0.95f};  // 0.85 m at 45 degrees is still inside 1.28 m
  LocalOccupancy g;
  EXPECT_EQ(scan_to_local_occupancy(scan, {}, g), 1);
  EXPECT_EQ(g.at(3, 124), 0.0f);  // (x, y) = (0.601, 0.601) m
  EXPECT_EQ(count_free(g, [](int, int) { return true; }), 128 * 128 - 4);  // hit to corner
}

TEST(ScanOccupancy, BeamsWithoutAnAngleAreIgnored) {
  Scan scan;
  scan.angles_rad = {0.0f};
  scan.ranges_m = {0.5f, 0.5f, 0.5f};
  LocalOccupancy g;
  EXPECT_EQ(scan_to_local_occupancy(scan, {}, g), 1);
  ScanOccupancyParams conical;
  conical.conical_rays = true;
  EXPECT_EQ(scan_to_local_occupancy(scan, conical, g), 1);
}

TEST(ScanOccupancy, ThinRaysSpeckleBehindACircularWallWideAndConicalRaysDoNot) {
  const Scan room = full_circle_scan(360, [](double) { return 0.40; });
  LocalOccupancy g;
  ASSERT_EQ(scan_to_local_occupancy(room, {}, g), 360);
  // 2 px margin: the wall pixels themselves are quantised and may sit just inside the circle.
  EXPECT_GT(free_behind_circle(g, 40.0, 2.0), 50);

  ScanOccupancyParams wide;
  wide.ray_width_px = 3;
  ASSERT_EQ(scan_to_local_occupancy(room, wide, g), 360);
  EXPECT_EQ(free_behind_circle(g, 40.0, 2.0), 0);

  ScanOccupancyParams conical;
  conical.conical_rays = true;
  ASSERT_EQ(scan_to_local_occupancy(room, conical, g), 360);
  EXPECT_EQ(free_behind_circle(g, 40.0, 2.0), 0);
  // The wedges start at the wall: the inside of the room stays free.
  EXPECT_EQ(count_free(g, [](int r, int c) { return std::hypot(r + 0.5 - 64, c + 0.5 - 64) < 38; }),
            count_free(LocalOccupancy{}, [](int r, int c) {
              return std::hypot(r + 0.5 - 64, c + 0.5 - 64) < 38;
            }));
}

TEST(ScanOccupancy, ConicalRaysStayInsideTheirSectorForASparseScan) {
  // Two beams 90 degrees apart: the 5-degree cap keeps each cone narrow.
  Scan scan;
  scan.angles_rad = {0.0f, static_cast<float>(kPi / 2)};
  scan.ranges_m = {0.3f, 0.3f};
  ScanOccupancyParams conical;
  conical.conical_rays = true;
  LocalOccupancy g;
  ASSERT_EQ(scan_to_local_occupancy(scan, conical, g), 2);
  // At 0.6 m ahead a 5-degree half cone is ~5 px wide either side; 45 degrees off is free.
  EXPECT_EQ(g.at(63, 124), 0.0f);
  EXPECT_EQ(g.at(63 - 4, 124), 0.0f);
  EXPECT_EQ(g.at(63 - 10, 124), 1.0f);
  EXPECT_EQ(g.at(20, 108), 1.0f);
}

TEST(ScanOccupancy, WallAheadThresholds) {
  LocalOccupancy g;
  const auto wall_ahead_of = [&g](double d_m, double yaw_rad) {
    const Scan s = full_circle_scan(720, [=](double a) { return wall_ahead_at(d_m, a - yaw_rad); });
    scan_to_local_occupancy(s, {}, g);
    return wall_ahead(g);
  };
  EXPECT_TRUE(wall_ahead_of(0.2, 0.0));
  EXPECT_GT(front_occupied_fraction(g), 0.99);
  EXPECT_FALSE(wall_ahead_of(0.6, 0.0));  // only its last 4 of 42 columns
  EXPECT_GT(front_occupied_fraction(g), 0.0);
  EXPECT_FALSE(wall_ahead_of(0.2, kPi / 2));  // on the left
  EXPECT_LT(front_occupied_fraction(g), 0.1);  // grazes the ninth's top 2 rows
  EXPECT_FALSE(wall_ahead_of(0.2, -kPi / 2));  // on the right
  EXPECT_FALSE(wall_ahead_of(0.2, kPi));       // behind
  EXPECT_TRUE(wall_ahead_of(0.2, 0.0));
  EXPECT_TRUE(wall_ahead(g, 0.5));
  EXPECT_FALSE(wall_ahead(g, 1.0));
}

TEST(ScanOccupancy, WallAheadLooksAtTheCellAheadOfAWiderGrid) {
  // 128 px spanning 5 cells: the cell ahead is cols [78, 103), 0.14 .. 0.39 m. A wall 0.5 m ahead
  // is in the front ninth of the 3-cell view (0.22 .. 0.64 m) but beyond the next of 5 cells.
  LocalOccupancy g;
  scan_to_local_occupancy(full_circle_scan(720, [](double a) { return wall_ahead_at(0.5, a); }), {}, g);
  EXPECT_TRUE(wall_ahead(g, 0.25, 3));
  EXPECT_FALSE(wall_ahead(g, 0.25, 5));
  scan_to_local_occupancy(full_circle_scan(720, [](double a) { return wall_ahead_at(0.2, a); }), {}, g);
  EXPECT_TRUE(wall_ahead(g, 0.25, 5));
  EXPECT_NEAR(front_occupied_fraction(g, 5), (103.0 - 84.0) / 25.0, 0.05);
  EXPECT_THROW(front_occupied_fraction(g, 4), std::invalid_argument);
  EXPECT_THROW(front_occupied_fraction(g, 1), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
