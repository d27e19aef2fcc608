// The obstacle stop: its direct front-region count against the grid estimators build, and its
// verdicts (obstacle, stale scan, no scan).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

#include "estimators/scan_occupancy.hpp"
#include "hal/types.hpp"
#include "rt/obstacle_stop.hpp"

namespace cmn::rt {
namespace {

constexpr double kPi = std::numbers::pi;

// Beams equally spaced over 360 degrees from `first_rad`, ranges from `range_of(angle)`.
template <class RangeOf>
std::unique_ptr<hal::ScanSample> make_scan(int beams, RangeOf range_of, double first_rad = 0.0) {
  auto s = std::make_unique<hal::ScanSample>();
  s->stamp_ns = 1;
  s->beams = static_cast<std::uint32_t>(beams);
  for (int i = 0; i < beams; ++i) {
    const double a = first_rad + 2.0 * kPi * i / beams;
    s->angles_rad[static_cast<std::size_t>(i)] = static_cast<float>(std::remainder(a, 2.0 * kPi));
    s->ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(range_of(a));
  }
  return s;
}

// Range to the line x cos(n) + y sin(n) = d (a wall with normal n at distance d), inf if behind.
double wall_range(double angle, double normal_rad, double d) {
  const double c = std::cos(angle - normal_rad);
  return c > 1e-9 ? d / c : std::numeric_limits<double>::infinity();
}

double grid_fraction(const hal::ScanSample& s, const ObstacleStopParams& p) {
  LocalOccupancy grid(p.grid);
  ScanOccupancyParams sp;
  sp.ray_width_px = p.ray_width_px;
  scan_to_local_occupancy(hal::to_scan(s), sp, grid);
  return front_occupied_fraction(grid, p.cells);
}

void expect_direct_matches_grid(const hal::ScanSample& s, const ObstacleStopParams& p,
                                const char* what) {
  ObstacleStop stop(p);
  const double direct = stop.rt_front_occupied_fraction(s);
  const double grid = grid_fraction(s, p);
  // The direct count steps the same lines with the same arithmetic, so it marks the very same
  // pixels: equal, not merely close.
  EXPECT_DOUBLE_EQ(direct, grid)
      << what << " size " << p.grid.size_px << " width " << p.ray_width_px << " cells " << p.cells;
}

std::vector<ObstacleStopParams> param_sets() {
  std::vector<ObstacleStopParams> out;
  for (const int width : {1, 3}) {
    for (const int cells : {3, 5}) {
      ObstacleStopParams p;
      p.ray_width_px = width;
      p.cells = cells;
      out.push_back(p);
      p.grid = {64, 0.03};
      out.push_back(p);
      p.grid = {200, 0.005};
      out.push_back(p);
    }
  }
  return out;
}

TEST(ObstacleStopRegion, DirectCountMatchesTheGridOnStructuredScans) {
  for (const ObstacleStopParams& p : param_sets()) {
    for (const int beams : {90, 360, 1440}) {
      for (const double d : {0.2, 0.3, 0.45, 0.6, 0.9}) {
        expect_direct_matches_grid(*make_scan(beams, [d](double a) { return wall_range(a, 0.0, d); }), p,
                                   "wall ahead");
        expect_direct_matches_grid(*make_scan(beams, [d](double a) { return wall_range(a, 0.4, d); }), p,
                                   "slanted wall");
        // A corridor: walls left and right at d, open ahead.
        expect_direct_matches_grid(*make_scan(beams,
                                              [d](double a) {
                                                return std::min(wall_range(a, kPi / 2, d),
                                                                wall_range(a, -kPi / 2, d));
                                              }),
                                   p, "corridor");
        // A box around the robot, half a beam off the axes.
        expect_direct_matches_grid(*make_scan(beams,
                                              [d](double a) {
                                                double r = std::numeric_limits<double>::infinity();
                                                for (int k = 0; k < 4; ++k) r = std::min(r, wall_range(a, k * kPi / 2, d));
                                                return r;
                                              },
                                              kPi / beams),
                                   p, "box");
      }
    }
  }
}

TEST(ObstacleStopRegion, DirectCountMatchesTheGridOnRandomScans) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> range(0.0, 1.2), angle(-kPi, kPi), u(0.0, 1.0);
  for (const ObstacleStopParams& p : param_sets()) {
    for (int trial = 0; trial < 20; ++trial) {
      auto s = std::make_unique<hal::ScanSample>();
      s->stamp_ns = 1;
      s->beams = static_cast<std::uint32_t>(50 + trial * 37);
      for (std::uint32_t i = 0; i < s->beams; ++i) {
        s->angles_rad[i] = static_cast<float>(angle(rng));  // unsorted, anywhere
        const double pick = u(rng);
        s->ranges_m[i] = pick < 0.05   ? std::numeric_limits<float>::quiet_NaN()
                         : pick < 0.1  ? 0.0f
                         : pick < 0.15 ? 0.01f  // below range_min
                                       : static_cast<float>(range(rng));
      }
      expect_direct_matches_grid(*s, p, "random");
    }
  }
}

TEST(ObstacleStopRegion, RegionIsTheFrontCentreNinthByDefault) {
  const ObstacleStop stop(ObstacleStopParams{});
  EXPECT_EQ(stop.region().row_begin, 42);
  EXPECT_EQ(stop.region().row_end, 86);
  EXPECT_EQ(stop.region().col_begin, 86);
  EXPECT_EQ(stop.region().col_end, 128);
}

TEST(ObstacleStopVerdict, WallAheadIsAnObstacleOpenSpaceIsClear) {
  ObstacleStop stop(ObstacleStopParams{});
  auto wall = make_scan(360, [](double a) { return wall_range(a, 0.0, 0.35); });
  wall->stamp_ns = 10'000'000'000;
  const ObstacleCheck blocked = stop.rt_check(wall->stamp_ns + 1'000'000, wall.get());
  EXPECT_EQ(blocked.verdict, ForwardVerdict::kObstacle);
  EXPECT_FALSE(blocked.forward_allowed());
  EXPECT_GT(blocked.occupied_fraction, 0.25);

  auto far = make_scan(360, [](double a) { return wall_range(a, 0.0, 2.0); });
  far->stamp_ns = wall->stamp_ns;
  const ObstacleCheck clear = stop.rt_check(far->stamp_ns, far.get());
  EXPECT_EQ(clear.verdict, ForwardVerdict::kClear);
  EXPECT_TRUE(clear.forward_allowed());
  EXPECT_DOUBLE_EQ(clear.occupied_fraction, 0.0);
}

TEST(ObstacleStopVerdict, ThresholdIsConfigurable) {
  auto wall = make_scan(360, [](double a) { return wall_range(a, 0.0, 0.5); });  // ~33% occupied
  ObstacleStopParams p;
  ObstacleStop lenient_stop([&] { ObstacleStopParams q = p; q.occupied_fraction = 0.5; return q; }());
  ObstacleStop default_stop(p);
  EXPECT_EQ(default_stop.rt_check(1, wall.get()).verdict, ForwardVerdict::kObstacle);
  EXPECT_EQ(lenient_stop.rt_check(1, wall.get()).verdict, ForwardVerdict::kClear);
}

TEST(ObstacleStopVerdict, StaleOrMissingScanForbidsForward) {
  ObstacleStop stop(ObstacleStopParams{});
  auto far = make_scan(360, [](double a) { return wall_range(a, 0.0, 2.0); });
  far->stamp_ns = 1'000'000'000;
  EXPECT_EQ(stop.rt_check(far->stamp_ns + 500'000'000, far.get()).verdict, ForwardVerdict::kClear);
  EXPECT_EQ(stop.rt_check(far->stamp_ns + 500'000'001, far.get()).verdict, ForwardVerdict::kScanStale);
  EXPECT_EQ(stop.rt_check(far->stamp_ns - 600'000'000, far.get()).verdict, ForwardVerdict::kScanStale);
  EXPECT_EQ(stop.rt_check(far->stamp_ns, nullptr).verdict, ForwardVerdict::kNoScan);
  far->stamp_ns = 0;
  EXPECT_EQ(stop.rt_check(5, far.get()).verdict, ForwardVerdict::kNoScan);
}

TEST(ObstacleStopVerdict, ParamsValidateNamesTheField) {
  ObstacleStopParams p;
  p.cells = 4;
  try {
    ObstacleStop stop(p);
    FAIL() << "accepted an even cell count";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cells"), std::string::npos) << e.what();
  }
  p = {};
  p.max_scan_age_s = 0.0;
  EXPECT_THROW(ObstacleStop{p}, std::invalid_argument);
  p = {};
  p.occupied_fraction = 1.0;
  EXPECT_THROW(ObstacleStop{p}, std::invalid_argument);
}

}  // namespace
}  // namespace cmn::rt
