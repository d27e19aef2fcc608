// cmnd's control thread in lockstep on a manual clock, against the mock HAL: commands in, twists
// out, events back, nothing allocated per period.

#include "daemon/runtime/control_thread.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hal/mock/mock_base.hpp"
#include "hal/mock/mock_lidar.hpp"
#include "hal/mock/unicycle_plant.hpp"
#include "rt/clock.hpp"
#include "tests/hal/allocations.hpp"

namespace cmn::daemon {
namespace {

// An empty room: every beam returns at 3 m.
hal::ScanSample open_scan(hal::TimeNs t) {
  hal::ScanSample s;
  s.stamp_ns = t;
  s.beams = 360;
  for (std::uint32_t i = 0; i < 360; ++i) {
    s.angles_rad[i] = static_cast<float>(i * std::numbers::pi / 180.0);
    s.ranges_m[i] = 3.0f;
  }
  return s;
}

struct Rig {
  rt::ManualClock clock{1'000'000'000};
  hal::mock::UnicyclePlant plant;
  hal::mock::MockBase base{"mock base", hal::mock::MockBase::unicycle(plant), [this] { return clock.now_ns(); }};
  hal::mock::MockLidar lidar{"mock lidar",
                             [](hal::TimeNs t, hal::ScanSample& out) {
                               out = open_scan(t - t % 100'000'000);  // a 10 Hz scanner
                               return true;
                             },
                             [this] { return clock.now_ns(); }};
  std::unique_ptr<ControlChannels> channels = std::make_unique<ControlChannels>();
  std::unique_ptr<ControlThread<rt::ManualClock>> control;

  Rig() {
    base.open();
    base.start();
    lidar.open();
    lidar.start();
    control = std::make_unique<ControlThread<rt::ManualClock>>(clock, 100.0, rt::ControlStepParams{}, base, lidar, *channels);
  }

  // Ticks until the terminal event of command `id` (or the guard runs out).
  std::optional<rt::Event> run_until_done(std::uint32_t id, int max_ticks = 3000) {
    for (int i = 0; i < max_ticks; ++i) {
      control->rt_run_ticks(1);
      rt::Event e;
      while (channels->events.try_pop(e))
        if (e.command_id == id && e.kind != rt::EventKind::kObstacleStop && e.kind != rt::EventKind::kStaleScan) return e;
    }
    return std::nullopt;
  }
};

TEST(ControlThread, RunsACommandFromTheQueueToItsEvent) {
  Rig rig;
  rig.control->rt_run_ticks(5);  // odometry frame set from the first valid pose
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::pivot_to(1, std::numbers::pi / 2)));
  const std::optional<rt::Event> turned = rig.run_until_done(1);
  ASSERT_TRUE(turned);
  EXPECT_EQ(turned->kind, rt::EventKind::kDone);
  EXPECT_NEAR(rig.plant.pose().yaw_rad, std::numbers::pi / 2, 0.02);

  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(2, 0.4, std::numbers::pi / 2)));
  const std::optional<rt::Event> drove = rig.run_until_done(2);
  ASSERT_TRUE(drove);
  EXPECT_EQ(drove->kind, rt::EventKind::kDone);
  EXPECT_NEAR(drove->travelled_m, 0.4, 0.02);
  EXPECT_NEAR(rig.plant.pose().y(), 0.4, 0.03);  // north, in the plant's frame
  EXPECT_GT(rig.control->heartbeat().load(), 100u);

  rt::LoopStats stats;
  std::uint64_t version = 0;
  ASSERT_EQ(rig.control->read_stats(stats, version), rt::SlotRead::kNew);
  EXPECT_EQ(stats.iterations, rig.control->heartbeat().load());
  ControlReport report;
  std::uint64_t rv = 0;
  ASSERT_EQ(rig.channels->report.read(report, rv), rt::SlotRead::kNew);
  EXPECT_GT(report.scans_seen, 0u);
  // The base only ever got finite twists within the limits.
  for (const auto& r : rig.base.recorder().records()) {
    ASSERT_TRUE(std::isfinite(r.twist.linear_mps) && std::isfinite(r.twist.angular_radps));
    EXPECT_LE(std::abs(r.twist.linear_mps), 0.3 + 1e-9);
    EXPECT_LE(std::abs(r.twist.angular_radps), 1.0 + 1e-9);
  }
}

TEST(ControlThread, APeriodAllocatesNothing) {
  Rig rig;
  rig.control->rt_run_ticks(10);
  std::uint32_t id = 1;
  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int round = 0; round < 20; ++round) {
    (void)rig.channels->commands.try_push(rt::Command::pivot_to(id++, round * 0.3));
    rig.control->rt_run_ticks(250);
    (void)rig.channels->commands.try_push(rt::Command::forward(id++, 0.2, round * 0.3));
    rig.control->rt_run_ticks(250);
    rt::Event e;
    while (rig.channels->events.try_pop(e)) {
    }
  }
  EXPECT_EQ(cmn::testing::g_allocations_on_this_thread - before, 0u) << "over 10,000 control periods";
}

}  // namespace
}  // namespace cmn::daemon
