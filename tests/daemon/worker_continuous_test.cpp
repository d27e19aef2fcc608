// navigation.mode continuous in the worker: a twist per period while the scan is fresh, and a
// stop, then nothing, once it is not (fail closed), against the real queues with no control
// thread (the test reads the commands the worker sends).

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

#include "daemon/runtime/worker.hpp"
#include "hal/mock/mock_lidar.hpp"
#include "tests/support/coarse_raycast.hpp"
#include "tests/support/map_text.hpp"

namespace cmn::daemon {
namespace {

hal::TimeNs steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Pops commands for up to `wait_s`; returns the first of `kind`, if any.
std::optional<rt::Command> next_of(ControlChannels& ch, rt::CommandKind kind, double wait_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  rt::Command c;
  while (std::chrono::steady_clock::now() < until) {
    while (ch.commands.try_pop(c))
      if (c.kind == kind) return c;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::nullopt;
}

// The worker's loop, with the particle filter's measurement on the worker alone or on a pool.
void twists_while_fresh_and_stops_when_not(int filter_threads) {
  auto map = std::make_shared<const CoarseMap>(testing::from_rows(
      {"##########", "#........#", "#..##....#", "#........#", "#.....#..#", "#........#", "##########"}));
  const Scan scan = testing::raycast_scan(*map, 2.5, 1.5, 0.0, 0.4, 360);
  std::atomic<bool> fresh{true};
  const hal::TimeNs t0 = steady_ns();
  hal::mock::MockLidar lidar(
      "mock lidar",
      [&](hal::TimeNs now, hal::ScanSample& out) {
        out = hal::to_sample(scan, fresh ? now : t0);
        return true;
      },
      steady_ns);
  lidar.open();
  lidar.start();
  ControlChannels channels;
  channels.report.write(ControlReport{});  // the control loop's pose: the odometry origin
  WorkerParams p;
  ContinuousNavigatorParams c;
  c.filter.initial_particles = c.filter.max_particles = 5000;
  c.filter.scale_min_m_per_cell = c.filter.scale_max_m_per_cell = 0.4;
  p.continuous = c;
  p.continuous_period_s = 0.02;
  p.continuous_filter_threads = filter_threads;
  Worker worker(map, p, {steady_ns, lidar, channels, {}, {}, {}, {}, {}, {}});
  ASSERT_TRUE(worker.set_goal(5, 7).ok);
  std::atomic<bool> shutdown{false};
  std::thread t([&] { worker.run(shutdown); });

  const std::optional<rt::Command> twist = next_of(channels, rt::CommandKind::kTwist, 5.0);
  ASSERT_TRUE(twist.has_value()) << "no twist while the scan was fresh";
  EXPECT_NEAR(twist->duration_s, 2.0 * p.continuous_period_s, 1e-12) << "the deadline: two periods";

  fresh = false;  // the LiDAR goes quiet: its latest scan ages
  EXPECT_TRUE(next_of(channels, rt::CommandKind::kStop, 5.0).has_value()) << "no stop once the scan went stale";
  EXPECT_FALSE(next_of(channels, rt::CommandKind::kTwist, 0.3).has_value()) << "a twist on a stale scan";
  EXPECT_EQ(worker.snapshot().last_command.result, "no fresh scan");

  fresh = true;
  EXPECT_TRUE(next_of(channels, rt::CommandKind::kTwist, 5.0).has_value()) << "no twist once the scan was back";
  EXPECT_TRUE(worker.snapshot().pose.has_value());
  shutdown.store(true);
  t.join();
}

TEST(WorkerContinuous, TwistsWhileTheScanIsFreshAndStopsWhenItIsNot) { twists_while_fresh_and_stops_when_not(1); }

TEST(WorkerContinuous, TheSameWithTheFilterOnAPoolOfThreads) { twists_while_fresh_and_stops_when_not(3); }

}  // namespace
}  // namespace cmn::daemon
