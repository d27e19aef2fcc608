// The mock HAL: replay by stamp, twist recording, closed loop on a unicycle, lifecycle, faults.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hal/mock/mock_base.hpp"
#include "hal/mock/mock_cameras.hpp"
#include "hal/mock/mock_lidar.hpp"
#include "tests/hal/allocations.hpp"

namespace cmn::hal::mock {
namespace {

using ::testing::HasSubstr;
constexpr TimeNs kMs = 1'000'000;
constexpr double kPi = std::numbers::pi;

BaseState odom_at(TimeNs stamp_ns, double x_m) {
  BaseState s;
  s.odom.stamp_ns = stamp_ns;
  s.odom.x_m = x_m;
  return s;
}

ScanSample scan_at(TimeNs stamp_ns, float range_m) {
  ScanSample s;
  s.stamp_ns = stamp_ns;
  s.beams = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    s.angles_rad[i] = static_cast<float>(i) * 1.5707964f;
    s.ranges_m[i] = range_m;
  }
  return s;
}

void open_and_start(Device& d) {
  d.open();
  d.start();
}

TEST(MockBase, ReplaysTheScriptByStamp) {
  ManualClock clock;
  const std::vector<BaseState> script = {odom_at(10 * kMs, 0.1), odom_at(20 * kMs, 0.2),
                                         odom_at(30 * kMs, 0.3)};
  MockBase base("mock base", script, clock.fn());
  BaseState out;
  EXPECT_FALSE(base.rt_read(out)) << "not started";
  open_and_start(base);
  clock.set_ns(5 * kMs);
  EXPECT_FALSE(base.rt_read(out)) << "before the first sample";
  clock.set_ns(15 * kMs);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_EQ(out.odom.x_m, 0.1);
  clock.set_ns(20 * kMs);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_EQ(out.odom.x_m, 0.2);
  clock.set_ns(99 * kMs);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_EQ(out.odom.stamp_ns, 30 * kMs);
}

TEST(MockBase, RecordsEveryTwistWithItsStampAndCountsTheIgnored) {
  ManualClock clock(1 * kMs);
  MockBase base("mock base", std::vector<BaseState>{}, clock.fn());
  base.rt_send_twist({9.0, 9.0});  // closed
  base.open();
  base.rt_send_twist({9.0, 9.0});  // open, not started
  base.start();
  base.rt_send_twist({0.1, 0.0});
  clock.set_ns(2 * kMs);
  base.rt_send_twist({0.2, -0.5});
  base.stop();
  base.rt_send_twist({9.0, 9.0});  // stopped
  EXPECT_EQ(base.ignored_twists(), 3u);
  const std::vector<TwistRecord> expected = {{1 * kMs, {0.1, 0.0}}, {2 * kMs, {0.2, -0.5}}};
  EXPECT_EQ(base.recorder().records(), expected);
  EXPECT_EQ(base.recorder().overwritten(), 0u);
}

TEST(MockBase, TheRingKeepsTheLatestAndCountsOverwrites) {
  ManualClock clock;
  MockBase base("mock base", std::vector<BaseState>{}, clock.fn(), 4);
  open_and_start(base);
  for (int k = 0; k < 10; ++k) {
    clock.set_ns(k);
    base.rt_send_twist({0.01 * k, 0.0});
  }
  const std::vector<TwistRecord> kept = base.recorder().records();
  ASSERT_EQ(kept.size(), 4u);
  EXPECT_EQ(kept.front().stamp_ns, 6);
  EXPECT_EQ(kept.back().stamp_ns, 9);
  EXPECT_EQ(base.recorder().total(), 10u);
  EXPECT_EQ(base.recorder().overwritten(), 6u);
}

TEST(MockBase, UnicyclePlantIntegratesTheStandingTwist) {
  ManualClock clock;
  UnicyclePlant plant(Pose2(0.0, -1.0, 0.0));
  MockBase base("mock base", MockBase::unicycle(plant), clock.fn());
  open_and_start(base);
  // A circle of radius 1 about the origin, half way round; resent at 100 Hz as a control loop
  // would (a twist stands for the deadman's 0.1 s only).
  const auto half_turn_ns = static_cast<TimeNs>(std::llround(2.0 * kPi * 1e9));
  for (TimeNs t = 0; t < half_turn_ns; t += 10 * kMs) {
    base.rt_send_twist({0.5, 0.5});
    clock.set_ns(std::min(t + 10 * kMs, half_turn_ns));
  }
  BaseState out;
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_NEAR(out.odom.x_m, 0.0, 1e-9);
  EXPECT_NEAR(out.odom.y_m, 1.0, 1e-9);
  EXPECT_NEAR(std::abs(out.odom.yaw_rad), kPi, 1e-9);
  EXPECT_EQ(out.odom.stamp_ns, clock.now_ns());
  EXPECT_EQ(out.odom.linear_mps, 0.5);
}

// A proportional controller closes the loop through the mock: it reads odometry, sends twists,
// and the plant ends where the controller wanted.
TEST(MockBase, ClosedLoopControllerReachesItsGoal) {
  ManualClock clock;
  UnicyclePlant plant;
  MockBase base("mock base", MockBase::unicycle(plant), clock.fn());
  open_and_start(base);
  BaseState odom;
  for (int tick = 0; tick < 1000; ++tick) {  // 10 s at 100 Hz
    ASSERT_TRUE(base.rt_read(odom));
    const double error_m = 1.0 - odom.odom.x_m;
    base.rt_send_twist({std::clamp(2.0 * error_m, -0.5, 0.5), 0.0});
    clock.advance_ns(10 * kMs);
  }
  EXPECT_NEAR(plant.pose().x(), 1.0, 1e-3);
  EXPECT_EQ(base.recorder().total(), 1000u);
  EXPECT_EQ(base.recorder().records().front().twist.linear_mps, 0.5);  // saturated at first
}

TEST(MockBase, StopMakesTheStandingTwistZero) {
  ManualClock clock;
  UnicyclePlant plant;
  MockBase base("mock base", MockBase::unicycle(plant), clock.fn());
  open_and_start(base);
  base.rt_send_twist({1.0, 0.0});
  clock.advance_s(0.08);  // within the deadman's 0.1 s
  BaseState out;
  ASSERT_TRUE(base.rt_read(out));
  base.stop();
  base.start();
  ASSERT_TRUE(base.rt_read(out));  // the restart integrates nothing under the old twist ...
  const double x = out.odom.x_m;
  clock.advance_s(0.05);
  ASSERT_TRUE(base.rt_read(out));  // ... and nothing after it
  EXPECT_NEAR(x, 0.08, 1e-9);
  EXPECT_EQ(base.deadman_trips(), 0u) << "a stop is not a deadman trip";
  EXPECT_EQ(out.odom.x_m, x);
}

// The deadman: a twist stands for the base's timeout (0.1 s by default), then the plant stops
// as if the firmware had; the next twist drives again.
TEST(MockBase, AStandingTwistLapsesAfterTheTimeout) {
  ManualClock clock;
  UnicyclePlant plant;
  MockBase base("mock base", MockBase::unicycle(plant), clock.fn());
  EXPECT_EQ(base.twist_timeout_s(), kDefaultTwistTimeoutS);
  open_and_start(base);
  BaseState out;
  ASSERT_TRUE(base.rt_read(out));
  base.rt_send_twist({1.0, 0.0});
  clock.advance_s(0.05);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_NEAR(out.odom.x_m, 0.05, 1e-9) << "within the timeout the twist stands";
  clock.advance_s(1.0);  // the control thread died
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_NEAR(out.odom.x_m, 0.1, 1e-9) << "driven for exactly the timeout";
  EXPECT_EQ(out.odom.linear_mps, 0.0);
  EXPECT_EQ(base.deadman_trips(), 1u);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_EQ(base.deadman_trips(), 1u) << "one lapse, one trip";
  base.rt_send_twist({1.0, 0.0});  // it came back
  clock.advance_s(0.05);
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_NEAR(out.odom.x_m, 0.15, 1e-9);
  EXPECT_EQ(base.deadman_trips(), 1u);
}

TEST(MockBase, TheTwistTimeoutIsAParameterWithinItsRange) {
  ManualClock clock;
  UnicyclePlant plant;
  MockBase base("mock base", MockBase::unicycle(plant), clock.fn(), 16, 0.3);
  EXPECT_DOUBLE_EQ(base.twist_timeout_s(), 0.3);
  open_and_start(base);
  base.rt_send_twist({1.0, 0.0});
  clock.advance_s(1.0);
  BaseState out;
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_NEAR(out.odom.x_m, 0.3, 1e-9);
  try {
    MockBase bad("mock base", MockBase::unicycle(plant), clock.fn(), 16, 2.0);
    ADD_FAILURE() << "a 2 s timeout was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("mock base: twist_timeout_s"));
  }
}

TEST(MockBase, LifecycleIsEnforcedWithClearMessages) {
  ManualClock clock;
  MockBase base("mock base", std::vector<BaseState>{}, clock.fn());
  try {
    base.start();
    ADD_FAILURE() << "start() before open() did not throw";
  } catch (const HalError& e) {
    EXPECT_STREQ(e.what(), "mock base: start() called in state closed; call open() first");
  }
  base.open();
  EXPECT_THROW(base.open(), HalError);
  base.start();
  EXPECT_THROW(base.start(), HalError);
  base.close();
  base.lifecycle().fail_next_open("no such port /dev/ttyUSB9");
  try {
    base.open();
    ADD_FAILURE() << "the injected open failure did not throw";
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("mock base: no such port /dev/ttyUSB9"));
  }
  EXPECT_EQ(base.state(), DeviceState::kClosed);
  EXPECT_NO_THROW(base.open());  // once only
}

TEST(MockBase, AnInjectedFailureIsLatchedUntilClose) {
  ManualClock clock;
  MockBase base("mock base", {odom_at(1, 0.1), odom_at(10 * kMs, 0.2)}, clock.fn());
  open_and_start(base);
  clock.set_ns(5 * kMs);
  base.lifecycle().fail();
  EXPECT_EQ(base.state(), DeviceState::kFailed);
  base.rt_send_twist({0.1, 0.0});
  EXPECT_EQ(base.ignored_twists(), 1u);
  clock.set_ns(50 * kMs);
  BaseState out;
  ASSERT_TRUE(base.rt_read(out));
  EXPECT_EQ(out.odom.x_m, 0.1) << "a failed base stopped producing at 5 ms";
  base.stop();
  EXPECT_EQ(base.state(), DeviceState::kFailed);
  base.close();
  EXPECT_EQ(base.state(), DeviceState::kClosed);
}

TEST(MockBase, UnsortedScriptIsRefused) {
  ManualClock clock;
  EXPECT_THROW(MockBase("b", {odom_at(2, 0.0), odom_at(1, 0.0)}, clock.fn()),
               std::invalid_argument);
  EXPECT_THROW(MockBase("b", MockBase::PlantFn{}, clock.fn()), std::invalid_argument);
}

TEST(MockBase, RtCallsDoNotAllocate) {
  ManualClock clock;
  UnicyclePlant plant;
  MockBase closed_loop("mock base", MockBase::unicycle(plant), clock.fn(), 128);
  MockBase replay("mock base", {odom_at(1, 0.1), odom_at(2, 0.2)}, clock.fn(), 128);
  open_and_start(closed_loop);
  open_and_start(replay);
  BaseState out;
  int reads = 0;
  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int k = 0; k < 10000; ++k) {  // wraps the 128-record ring many times
    clock.advance_ns(kMs);
    closed_loop.rt_send_twist({0.1, 0.1});
    replay.rt_send_twist({0.1, 0.1});
    reads += closed_loop.rt_read(out) ? 1 : 0;
    reads += replay.rt_read(out) ? 1 : 0;
    reads += closed_loop.state() == DeviceState::kRunning ? 1 : 0;
  }
  EXPECT_EQ(cmn::testing::g_allocations_on_this_thread - before, 0u);
  EXPECT_EQ(reads, 30000);
  EXPECT_EQ(closed_loop.recorder().overwritten(), 10000u - 128u);
}

// A control thread drives the mock while the test thread watches it (TSan checks the hand-off).
TEST(MockBase, AControlThreadAndAWatcherShareIt) {
  MockBase base("mock base", std::vector<BaseState>{odom_at(1, 0.5)}, steady_clock_fn());
  open_and_start(base);
  std::atomic<bool> go{true};
  std::thread control([&] {
    BaseState out;
    for (int k = 0; k < 20000 && go.load(); ++k) {
      base.rt_send_twist({0.001 * (k % 7), 0.0});
      (void)base.rt_read(out);
    }
  });
  while (base.recorder().total() < 100) {
    EXPECT_NE(base.state(), DeviceState::kFailed);
    std::this_thread::yield();
  }
  go.store(false);
  control.join();
  const auto records = base.recorder().records();
  ASSERT_GE(records.size(), 100u);
  EXPECT_TRUE(std::is_sorted(records.begin(), records.end(),
                             [](const TwistRecord& a, const TwistRecord& b) {
                               return a.stamp_ns < b.stamp_ns;
                             }));
}

TEST(MockLidar, ReplaysScansByStampAndFreezesWhenStale) {
  ManualClock clock;
  MockLidar lidar("mock lidar",
                  {scan_at(100 * kMs, 1.0f), scan_at(200 * kMs, 2.0f), scan_at(300 * kMs, 3.0f)},
                  clock.fn());
  auto out = std::make_unique<ScanSample>();
  open_and_start(lidar);
  clock.set_ns(50 * kMs);
  EXPECT_FALSE(lidar.rt_latest_scan(*out));
  clock.set_ns(150 * kMs);
  ASSERT_TRUE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(out->ranges_m[0], 1.0f);
  lidar.lifecycle().go_stale(true);
  EXPECT_EQ(lidar.state(), DeviceState::kStale);
  clock.set_ns(350 * kMs);
  ASSERT_TRUE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(out->stamp_ns, 100 * kMs) << "stale: the scan of the moment it stopped";
  lidar.lifecycle().go_stale(false);
  EXPECT_EQ(lidar.state(), DeviceState::kRunning);
  ASSERT_TRUE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(out->stamp_ns, 300 * kMs);
  lidar.lifecycle().fail();
  EXPECT_EQ(lidar.state(), DeviceState::kFailed);
  lidar.close();
  EXPECT_FALSE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(lidar.state(), DeviceState::kClosed);
}

TEST(MockLidar, ReplaysACallbackOfTime) {
  ManualClock clock;
  std::vector<TimeNs> asked;
  asked.reserve(8);
  MockLidar lidar(
      "mock lidar",
      [&asked](TimeNs t, ScanSample& out) {
        asked.push_back(t);
        out.stamp_ns = t / (100 * kMs) * (100 * kMs);  // a 10 Hz LiDAR
        out.beams = 0;
        return t >= 100 * kMs;
      },
      clock.fn());
  auto out = std::make_unique<ScanSample>();
  EXPECT_THROW(lidar.start(), HalError);
  open_and_start(lidar);
  clock.set_ns(50 * kMs);
  EXPECT_FALSE(lidar.rt_latest_scan(*out));
  clock.set_ns(250 * kMs);
  ASSERT_TRUE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(out->stamp_ns, 200 * kMs);
  lidar.lifecycle().go_stale(true);
  clock.set_ns(900 * kMs);
  ASSERT_TRUE(lidar.rt_latest_scan(*out));
  EXPECT_EQ(out->stamp_ns, 200 * kMs);
  EXPECT_EQ(asked, (std::vector<TimeNs>{50 * kMs, 250 * kMs, 250 * kMs}));
}

TEST(MockLidar, RtLatestScanDoesNotAllocate) {
  ManualClock clock;
  std::vector<ScanSample> scans;
  for (int k = 1; k <= 50; ++k) scans.push_back(scan_at(k * 100 * kMs, static_cast<float>(k)));
  MockLidar lidar("mock lidar", std::move(scans), clock.fn());
  open_and_start(lidar);
  auto out = std::make_unique<ScanSample>();
  int got = 0;
  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int k = 0; k < 10000; ++k) {
    clock.advance_ns(kMs);
    got += lidar.rt_latest_scan(*out) ? 1 : 0;
  }
  EXPECT_EQ(cmn::testing::g_allocations_on_this_thread - before, 0u);
  EXPECT_EQ(got, 10000 - 99);
  EXPECT_EQ(out->ranges_m[0], 50.0f);
}

TEST(MockCamera, DepthAndColourReplayByStamp) {
  ManualClock clock;
  const DepthGeometry geometry{2, 1, {1.0, 1.0, 0.5, 0.0}, {}, 0.001};
  DepthFrameSample c1, c2;
  c1.stamp_ns = 10;
  c2.stamp_ns = 20;
  for (DepthFrameSample* f : {&c1, &c2}) {
    f->width_px = 2;
    f->height_px = 1;
    f->stride_bytes = 4;
  }
  c1.z16 = {0xe8, 0x03, 0, 0};     // 1000, 0
  c2.z16 = {0xd0, 0x07, 0xb8, 0x0b};  // 2000, 3000
  MockDepthCamera depth("mock depth", {c1, c2}, geometry, clock.fn());
  DepthFrameSample wrong = c1;
  wrong.width_px = 3;
  EXPECT_THROW(MockDepthCamera("bad", {wrong}, geometry, clock.fn()), std::invalid_argument);
  ColorImage image;
  image.stamp_ns = 15;
  image.width_px = 2;
  image.height_px = 1;
  image.rgb = {1, 2, 3, 4, 5, 6};
  MockColorCamera colour("mock colour", {image}, clock.fn());
  DepthFrameSample frame;
  ColorImage got;
  EXPECT_THROW(depth.start(), HalError);
  open_and_start(depth);
  open_and_start(colour);
  clock.set_ns(12);
  ASSERT_TRUE(depth.latest_depth(frame));
  EXPECT_EQ(frame.view().at(0, 0), 1000);
  EXPECT_EQ(frame.view().at(1, 0), 0);
  EXPECT_EQ(depth.geometry().width_px, 2);
  EXPECT_FALSE(colour.latest_image(got));
  clock.set_ns(25);
  ASSERT_TRUE(depth.latest_depth(frame));
  EXPECT_EQ(frame.view().at(1, 0), 3000);
  ASSERT_TRUE(colour.latest_image(got));
  EXPECT_EQ(got.rgb, image.rgb);
  colour.lifecycle().fail();
  EXPECT_EQ(colour.state(), DeviceState::kFailed);
  EXPECT_EQ(depth.state(), DeviceState::kRunning);
  ColorImage earlier = image;
  earlier.stamp_ns = 5;
  EXPECT_THROW(MockColorCamera("c", {image, earlier}, clock.fn()), std::invalid_argument);
}

}  // namespace
}  // namespace cmn::hal::mock
