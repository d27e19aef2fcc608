// The obstacle stop: the footprint corridor and its stopping distance, and fail-closed verdicts
// (no scan, stale scan, a scan blind in the direction of travel).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include "hal/types.hpp"
#include "rt/obstacle_stop.hpp"
#include "tests/rt/scan_world.hpp"

namespace cmn::rt {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr hal::TimeNs kStamp = 10'000'000'000;
using testing::Disc;
using testing::room_scan;

ObstacleCheck check_at(const ObstacleStop& stop, const hal::ScanSample& s, double speed_mps, bool backward = false) {
  return stop.rt_check(s.stamp_ns, &s, speed_mps, backward);
}

TEST(ObstacleStopCorridor, ReachIsTheFootprintPlusTheStoppingDistance) {
  const ObstacleStop stop(ObstacleStopParams{});  // radius 0.18, margin 0.03, 0.5 m/s^2, 50 ms
  EXPECT_DOUBLE_EQ(stop.reach_m(0.0, 0.0), 0.21);
  // 0.3 m/s: 0.09 m of braking, 15 mm of latency, 30 mm for a scan 0.1 s old.
  EXPECT_NEAR(stop.reach_m(0.3, 0.1), 0.21 + 0.09 + 0.015 + 0.03, 1e-12);
  EXPECT_NEAR(stop.reach_m(-0.3, 0.1), stop.reach_m(0.3, 0.1), 1e-12);  // a speed's sign does not matter
  EXPECT_DOUBLE_EQ(stop.reach_m(std::numeric_limits<double>::quiet_NaN(), 0.0), 0.21);
}

// Posts of 2, 4 and 6 cm at 0.2 to 0.5 m ahead, on the axis and at the footprint's edge: each
// trips the stop once the robot is inside its stopping distance, whatever its size.
TEST(ObstacleStopCorridor, AnyPostInsideTheCorridorTrips) {
  const ObstacleStop stop(ObstacleStopParams{});
  for (const double diameter : {0.02, 0.04, 0.06}) {
    for (const double ahead : {0.2, 0.3, 0.4, 0.5}) {
      for (const double side : {0.0, 0.18, -0.18, 0.2}) {
        const Disc post{ahead + diameter / 2, side, diameter / 2};
        auto s = room_scan(720, {post});
        s->stamp_ns = kStamp;
        // Fast enough that the reach passes the post's near side.
        const double near_m = ahead;
        double speed = 0.0;
        while (stop.reach_m(speed, 0.0) < near_m + 0.005) speed += 0.01;
        const ObstacleCheck c = check_at(stop, *s, speed);
        EXPECT_EQ(c.verdict, ForwardVerdict::kObstacle)
            << diameter * 100 << " cm post " << ahead << " m ahead, " << side << " m aside, at " << speed << " m/s";
        EXPECT_NEAR(c.nearest_m, near_m, 0.02);
        // And well short of the stopping distance it does not (the robot may still approach).
        if (ahead >= 0.3) {
          EXPECT_EQ(check_at(stop, *s, 0.0).verdict, ForwardVerdict::kClear)
              << diameter * 100 << " cm post " << ahead << " m ahead at rest";
        }
      }
    }
  }
}

TEST(ObstacleStopCorridor, ThingsBesideTheCorridorOrBehindDoNotTripForward) {
  const ObstacleStop stop(ObstacleStopParams{});
  // Walls 0.25 m to either side (a corridor 0.5 m wide for a 0.36 m robot) and one just behind.
  auto s = room_scan(720, {}, [](double a) {
    double r = testing::wall_range(a, kPi / 2, 0.25);
    r = std::min(r, testing::wall_range(a, -kPi / 2, 0.25));
    return std::min(r, testing::wall_range(a, kPi, 0.2));
  });
  s->stamp_ns = kStamp;
  EXPECT_EQ(check_at(stop, *s, 0.3).verdict, ForwardVerdict::kClear);
  EXPECT_EQ(check_at(stop, *s, 0.3, true).verdict, ForwardVerdict::kObstacle);  // backing into the wall
}

TEST(ObstacleStopCorridor, StoppingDistanceGrowsWithSpeedAndScanAge) {
  const ObstacleStop stop(ObstacleStopParams{});
  auto s = room_scan(720, {Disc{0.29, 0.0, 0.01}});  // its near side 0.28 m ahead
  s->stamp_ns = kStamp;
  EXPECT_EQ(stop.rt_check(kStamp, s.get(), 0.1).verdict, ForwardVerdict::kClear);
  EXPECT_EQ(stop.rt_check(kStamp, s.get(), 0.3).verdict, ForwardVerdict::kObstacle);
  // At 0.2 m/s the fresh scan is clear; the same scan 0.2 s later reaches 4 cm further.
  EXPECT_EQ(stop.rt_check(kStamp, s.get(), 0.2).verdict, ForwardVerdict::kClear);
  EXPECT_EQ(stop.rt_check(kStamp + 200'000'000, s.get(), 0.2).verdict, ForwardVerdict::kObstacle);
}

TEST(ObstacleStopBlind, NoValidReturnsIsNotClear) {
  const ObstacleStop stop(ObstacleStopParams{});
  // An RPLIDAR spinning up: stamped scans of zeros. Then NaN, inf and below range_min.
  for (const float bad : {0.0f, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                          0.01f, 50.0f}) {
    auto s = room_scan(360, {});
    s->stamp_ns = kStamp;
    for (std::uint32_t i = 0; i < s->beams; ++i) s->ranges_m[i] = bad;
    const ObstacleCheck c = check_at(stop, *s, 0.0);
    EXPECT_EQ(c.verdict, ForwardVerdict::kScanInvalid) << bad;
    EXPECT_FALSE(c.forward_allowed());
    EXPECT_EQ(c.valid_returns, 0);
  }
  auto empty = room_scan(360, {});
  empty->stamp_ns = kStamp;
  empty->beams = 0;
  EXPECT_EQ(check_at(stop, *empty, 0.0).verdict, ForwardVerdict::kScanInvalid);
}

TEST(ObstacleStopBlind, CoverageOfTheSectorOfTravelCounts) {
  const ObstacleStop stop(ObstacleStopParams{});
  auto s = room_scan(360, {});
  s->stamp_ns = kStamp;
  // A dirty window over the front 120 degrees: the rest of the scan sees the room.
  for (std::uint32_t i = 0; i < s->beams; ++i)
    if (std::abs(s->angles_rad[i]) < kPi / 3) s->ranges_m[i] = 0.0f;
  EXPECT_EQ(check_at(stop, *s, 0.0).verdict, ForwardVerdict::kScanInvalid);
  EXPECT_EQ(check_at(stop, *s, 0.0, true).verdict, ForwardVerdict::kClear);  // the way back is seen
  // A few dropouts ahead are fine.
  auto d = room_scan(360, {});
  d->stamp_ns = kStamp;
  for (std::uint32_t i = 0; i < d->beams; i += 3) d->ranges_m[i] = 0.0f;
  EXPECT_EQ(check_at(stop, *d, 0.0).verdict, ForwardVerdict::kClear);
}

TEST(ObstacleStopVerdict, StaleOrMissingScanForbidsMotion) {
  ObstacleStopParams p;
  p.max_scan_age_s = 0.25;
  const ObstacleStop stop(p);
  auto s = room_scan(360, {});
  s->stamp_ns = 1'000'000'000;
  EXPECT_EQ(stop.rt_check(s->stamp_ns + 250'000'000, s.get(), 0.0).verdict, ForwardVerdict::kClear);
  EXPECT_EQ(stop.rt_check(s->stamp_ns + 250'000'001, s.get(), 0.0).verdict, ForwardVerdict::kScanStale);
  EXPECT_EQ(stop.rt_check(s->stamp_ns - 300'000'000, s.get(), 0.0).verdict, ForwardVerdict::kScanStale);
  EXPECT_EQ(stop.rt_check(s->stamp_ns, nullptr, 0.0).verdict, ForwardVerdict::kNoScan);
  s->stamp_ns = 0;
  EXPECT_EQ(stop.rt_check(5, s.get(), 0.0).verdict, ForwardVerdict::kNoScan);
}

TEST(ObstacleStopVerdict, ParamsValidateNamesTheField) {
  const auto message = [](ObstacleStopParams p) {
    try {
      ObstacleStop stop(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  ObstacleStopParams p;
  p.max_scan_age_s = 5.0;
  EXPECT_NE(message(p).find("max_scan_age_s"), std::string::npos) << message(p);
  p = {};
  p.robot_radius_m = 0.0;
  EXPECT_NE(message(p).find("robot_radius_m"), std::string::npos);
  p = {};
  p.coverage.min_valid_returns = 0;
  EXPECT_NE(message(p).find("min_valid_returns"), std::string::npos);
  p = {};
  p.decel_mps2 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(p).find("decel_mps2"), std::string::npos);
}

}  // namespace
}  // namespace cmn::rt
