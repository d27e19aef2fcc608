// cmnd's control thread in lockstep on a manual clock, against the mock HAL: commands in, twists
// out, events back, nothing allocated per period.

#include "daemon/runtime/control_thread.hpp"

#include <gtest/gtest.h>

#include <atomic>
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

// Ticks `control` until the terminal event of command `id` (or the guard runs out).
std::optional<rt::Event> run_until_terminal(ControlThread<rt::ManualClock>& control, ControlChannels& channels,
                                            std::uint32_t id, int max_ticks = 3000) {
  for (int i = 0; i < max_ticks; ++i) {
    control.rt_run_ticks(1);
    rt::Event e;
    while (channels.events.try_pop(e))
      if (e.command_id == id && e.kind != rt::EventKind::kObstacleStop && e.kind != rt::EventKind::kStaleScan) return e;
  }
  return std::nullopt;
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

  std::optional<rt::Event> run_until_done(std::uint32_t id, int max_ticks = 3000) {
    return run_until_terminal(*control, *channels, id, max_ticks);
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

// The twist the base got last.
hal::Twist last_twist(const hal::mock::MockBase& base) { return base.recorder().records().back().twist; }

// SIGTERM (halt) or the operator's stop mid-forward and mid-pivot: the very next period sends
// zero and ends the command, whatever the worker is doing (nothing is queued).
TEST(ControlThread, StopSignalZeroesTheTwistWithinOnePeriod) {
  for (const bool halt : {true, false}) {
    for (const bool pivot : {false, true}) {
      Rig rig;
      rig.control->rt_run_ticks(5);
      ASSERT_TRUE(rig.channels->commands.try_push(pivot ? rt::Command::pivot_to(1, 3.0) : rt::Command::forward(1, 2.0, 0.0)));
      rig.control->rt_run_ticks(80);
      const hal::Twist moving = last_twist(rig.base);
      EXPECT_NE(moving, hal::Twist{});
      if (halt) rig.channels->stop.request_halt();
      else rig.channels->stop.request_operator_stop();
      rig.control->rt_run_ticks(1);
      EXPECT_EQ(last_twist(rig.base), hal::Twist{}) << (pivot ? "pivot" : "forward");
      rt::Event e;
      bool cancelled = false;
      while (rig.channels->events.try_pop(e))
        cancelled = cancelled || (e.command_id == 1 && e.kind == rt::EventKind::kCancelled &&
                                  (e.flags & (halt ? rt::fault::kHalt : rt::fault::kOperatorStop)));
      EXPECT_TRUE(cancelled);
      // Latched: a new command is refused and nothing moves.
      ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(2, 1.0, 0.0)));
      const std::optional<rt::Event> refused = rig.run_until_done(2, 5);
      ASSERT_TRUE(refused);
      EXPECT_EQ(refused->kind, rt::EventKind::kFault);
      rig.control->rt_run_ticks(50);
      EXPECT_EQ(last_twist(rig.base), hal::Twist{});
      if (!halt) {  // resume clears the operator's stop (never the halt)
        rig.channels->stop.clear_operator_stop();
        ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(3, 0.3, 0.0)));
        const std::optional<rt::Event> drove = rig.run_until_done(3);
        ASSERT_TRUE(drove);
        EXPECT_EQ(drove->kind, rt::EventKind::kDone);
      }
    }
  }
}

// A base whose reads fail now and then (a lost packet, a contended slot), around the mock.
class GlitchyBase final : public hal::Base {
 public:
  explicit GlitchyBase(hal::Base& inner) : inner_(inner) {}
  void open() override { inner_.open(); }
  void start() override { inner_.start(); }
  void stop() noexcept override { inner_.stop(); }
  void close() noexcept override { inner_.close(); }
  hal::DeviceState state() const noexcept override { return inner_.state(); }
  std::string name() const override { return "glitchy " + inner_.name(); }
  void rt_send_twist(const hal::Twist& t) noexcept override { inner_.rt_send_twist(t); }
  double twist_timeout_s() const noexcept override { return inner_.twist_timeout_s(); }
  std::uint64_t deadman_trips() const noexcept override { return inner_.deadman_trips(); }
  bool rt_read(hal::BaseState& out) noexcept override {
    ++reads_;
    if (reads_ >= fail_from_ && reads_ < fail_to_) {
      out = hal::BaseState{};  // whatever a failed read leaves behind must not matter
      return false;
    }
    return inner_.rt_read(out);
  }
  std::uint64_t reads_ = 0, fail_from_ = 0, fail_to_ = 0;

 private:
  hal::Base& inner_;
};

TEST(ControlThread, OneFailedOdometryReadIsNotAFaultAStalledBaseIs) {
  Rig rig;
  GlitchyBase glitchy(rig.base);
  ControlThread<rt::ManualClock> control(rig.clock, 100.0, rt::ControlStepParams{}, glitchy, rig.lidar, *rig.channels);
  control.rt_run_ticks(5);
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(1, 0.5, 0.0)));
  glitchy.fail_from_ = glitchy.reads_ + 30;
  glitchy.fail_to_ = glitchy.fail_from_ + 2;  // two lost reads, 20 ms: the last good sample is fresh
  std::optional<rt::Event> end = run_until_terminal(control, *rig.channels, 1);
  ASSERT_TRUE(end);
  EXPECT_EQ(end->kind, rt::EventKind::kDone) << rt::event_kind_name(end->kind) << " flags " << end->flags;
  // Reads failing for longer than max_odom_age_s: the last sample goes stale and motion stops.
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(2, 2.0, 0.0)));
  glitchy.fail_from_ = glitchy.reads_ + 30;
  glitchy.fail_to_ = glitchy.fail_from_ + 1000;
  end = run_until_terminal(control, *rig.channels, 2);
  ASSERT_TRUE(end);
  EXPECT_EQ(end->kind, rt::EventKind::kFault);
  EXPECT_TRUE(end->flags & rt::fault::kOdometryInvalid);
  EXPECT_EQ(rig.base.recorder().records().back().twist, hal::Twist{});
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

// A device whose state the test sets: what a driver reports while its samples still look fresh
// (an ODrive axis error with encoders still streaming, a lidar whose health says error).
class StateDevice final : public hal::Device {
 public:
  void open() override {}
  void start() override {}
  void stop() noexcept override {}
  void close() noexcept override {}
  hal::DeviceState state() const noexcept override { return state_.load(); }
  std::string name() const override { return "depth camera"; }
  std::atomic<hal::DeviceState> state_{hal::DeviceState::kRunning};
};

bool cancelled_for_device(ControlChannels& channels, std::uint32_t id) {
  rt::Event e;
  bool found = false;
  while (channels.events.try_pop(e))
    found = found || (e.command_id == id && e.kind == rt::EventKind::kCancelled && (e.flags & rt::fault::kDeviceFault));
  return found;
}

// Fail closed on what a driver says, not only on how old its samples are: the period after a
// watched device leaves kRunning sends zero and ends the command; once it runs again, the next
// command drives. Not latched (the worker waits for the devices before its next command).
TEST(ControlThread, ADeviceThatIsNotRunningStopsTheRobotWithinOnePeriod) {
  for (const int which : {0, 1, 2}) {  // the LiDAR goes stale, the base fails, an extra device fails
    Rig rig;
    StateDevice camera;
    const hal::Device* extra[] = {&camera};
    rig.control = std::make_unique<ControlThread<rt::ManualClock>>(rig.clock, 100.0, rt::ControlStepParams{}, rig.base,
                                                                   rig.lidar, *rig.channels, extra);
    rig.control->rt_run_ticks(5);
    ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(1, 2.0, 0.0)));
    rig.control->rt_run_ticks(80);
    ASSERT_NE(last_twist(rig.base), hal::Twist{});
    if (which == 0) rig.lidar.lifecycle().go_stale(true);
    if (which == 1) rig.base.lifecycle().fail();
    if (which == 2) camera.state_ = hal::DeviceState::kFailed;
    rig.control->rt_run_ticks(1);
    ControlReport report;
    std::uint64_t rv = 0;
    ASSERT_EQ(rig.channels->report.read(report, rv), rt::SlotRead::kNew);
    EXPECT_EQ(report.controller.twist, hal::Twist{}) << which;  // what was sent (a failed mock records nothing)
    if (which != 1) {
      EXPECT_EQ(last_twist(rig.base), hal::Twist{}) << which;
    }
    EXPECT_TRUE(cancelled_for_device(*rig.channels, 1)) << which;
    EXPECT_EQ(report.device_fault_periods, 1u);
    EXPECT_TRUE(report.controller.external_stop & rt::fault::kDeviceFault);
    ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(2, 0.3, 0.0)));
    const std::optional<rt::Event> refused = rig.run_until_done(2, 5);
    ASSERT_TRUE(refused);
    EXPECT_NE(refused->kind, rt::EventKind::kDone);
    if (which == 1) continue;  // a failed mock base stays failed until closed
    if (which == 0) rig.lidar.lifecycle().go_stale(false);
    if (which == 2) camera.state_ = hal::DeviceState::kRunning;
    rig.control->rt_run_ticks(2);
    ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(3, 0.3, 0.0)));
    const std::optional<rt::Event> drove = rig.run_until_done(3);
    ASSERT_TRUE(drove);
    EXPECT_EQ(drove->kind, rt::EventKind::kDone) << which;
  }
}

// What the depth camera saw in the way (issue 13) stops a forward the LiDAR's open scan would let
// through, while valid, placed by the robot's odometry pose: a table top 0.5 m ahead blocks, the
// same point behind the robot after a half turn does not, and an expired one counts for nothing.
TEST(ControlThread, TheCamerasObstaclesJoinTheScanForTheObstacleStop) {
  Rig rig;
  rig.control->rt_run_ticks(5);
  const auto publish = [&](float x_m, float y_m, double valid_s) {
    auto c = std::make_unique<CameraObstacles>();
    c->valid_until_ns = rig.clock.now_ns() + static_cast<hal::TimeNs>(valid_s * 1e9);
    for (std::uint32_t i = 0; i < 20; ++i) {  // a 0.4 m edge across the way
      c->x_m[i] = x_m;
      c->y_m[i] = y_m - 0.2f + 0.02f * static_cast<float>(i);
    }
    c->count = 20;
    rig.channels->camera_obstacles.write(*c);
  };
  publish(0.5f, 0.0f, 60.0);
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(1, 1.0, 0.0)));
  const std::optional<rt::Event> stopped = rig.run_until_done(1);
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->kind, rt::EventKind::kBlocked);
  EXPECT_LT(rig.plant.pose().x(), 0.45);  // short of the edge
  ControlReport report;
  std::uint64_t rv = 0;
  ASSERT_EQ(rig.channels->report.read(report, rv), rt::SlotRead::kNew);
  EXPECT_GT(report.camera_merged_periods, 0u);

  // Turned half round, the edge is behind: the forward runs.
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::pivot_to(2, std::numbers::pi)));
  ASSERT_TRUE(rig.run_until_done(2));
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(3, 0.3, std::numbers::pi)));
  const std::optional<rt::Event> away = rig.run_until_done(3);
  ASSERT_TRUE(away);
  EXPECT_EQ(away->kind, rt::EventKind::kDone);

  // An edge 0.3 m ahead again, but already expired: no stop.
  const double x = rig.plant.pose().x(), y = rig.plant.pose().y();
  publish(static_cast<float>(x - 0.3), static_cast<float>(y), -1.0);
  ASSERT_TRUE(rig.channels->commands.try_push(rt::Command::forward(4, 0.5, std::numbers::pi)));
  const std::optional<rt::Event> past = rig.run_until_done(4);
  ASSERT_TRUE(past);
  EXPECT_EQ(past->kind, rt::EventKind::kDone);
}

}  // namespace
}  // namespace cmn::daemon
