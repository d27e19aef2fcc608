// SimRobot and its HAL views: lockstep stepping, the threaded physics, lifecycle and staleness.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <functional>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hal/sim/sim_backend.hpp"
#include "tests/hal/allocations.hpp"

namespace cmn::hal::sim {
namespace {

using ::testing::HasSubstr;
constexpr double kRes = 0.05;
constexpr TimeNs kMs = 1'000'000;

// A free room of 6 m x 3 m spanning world [0, 6] x [0, 3], walled by one occupied pixel.
WorldMap room() {
  WorldMap w;
  w.meta.resolution_m = kRes;
  w.meta.origin = Eigen::Vector3d(-kRes, -kRes, 0.0);
  w.width = 122;
  w.height = 62;
  w.cells.assign(static_cast<std::size_t>(w.width * w.height), Cell::kOccupied);
  for (int row = 1; row < w.height - 1; ++row) {
    for (int col = 1; col < w.width - 1; ++col) {
      w.cells[static_cast<std::size_t>(row * w.width + col)] = Cell::kFree;
    }
  }
  return w;
}

SimRobotParams lockstep() {
  SimRobotParams p;
  p.mode = SimMode::kLockstep;
  return p;
}

// A robot in lockstep at (1, 1.5) facing east, with both views started.
struct LockstepRig {
  explicit LockstepRig(const SimRobotParams& p = lockstep(), std::uint64_t seed = 1)
      : robot(room(), p, seed), base(robot), lidar(robot) {
    robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
    base.open();
    lidar.open();
    base.start();
    lidar.start();
  }
  SimRobot robot;
  SimBase base;
  SimLidar lidar;
};

TEST(SimBackendLockstep, ScansArriveAtTheLidarRateWithSimStamps) {
  LockstepRig rig;
  ScanSample scan;
  EXPECT_FALSE(rig.lidar.rt_latest_scan(scan));  // nothing before the first LiDAR period
  std::vector<TimeNs> stamps;
  for (int k = 0; k < 400; ++k) {  // 2 s in 5 ms physics steps
    rig.robot.advance(0.005);
    if (rig.lidar.rt_latest_scan(scan) && (stamps.empty() || stamps.back() != scan.stamp_ns)) {
      stamps.push_back(scan.stamp_ns);
      EXPECT_EQ(scan.stamp_ns, rig.robot.now_ns()) << "a scan is stamped with its step's time";
    }
  }
  ASSERT_EQ(stamps.size(), 20u);
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    EXPECT_EQ(stamps[i], static_cast<TimeNs>(i + 1) * 100 * kMs);
  }
  EXPECT_EQ(rig.robot.scans(), 20u);
  EXPECT_EQ(rig.robot.steps(), 400u);
  EXPECT_EQ(rig.robot.now_ns(), 2000 * kMs);
  EXPECT_EQ(scan.beams, 360u);
  EXPECT_NEAR(scan.ranges_m[0], 5.0, 0.1);  // the east wall, 5 m ahead (with range noise)

  // One long advance steps at the physics rate and skips no LiDAR deadline.
  rig.robot.advance(1.0);
  EXPECT_EQ(rig.robot.steps(), 600u);
  EXPECT_EQ(rig.robot.scans(), 30u);
}

TEST(SimBackendLockstep, OdometryIsStampedEveryStepAndFollowsTheTwist) {
  LockstepRig rig;
  BaseState state;
  rig.robot.advance(0.005);
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_EQ(state.odom.stamp_ns, 5 * kMs);
  EXPECT_EQ(state.odom.x_m, 0.0);  // no twist yet
  for (int k = 0; k < 200; ++k) {  // 1 s at 0.5 m/s
    rig.base.rt_send_twist({0.5, 0.0});
    rig.robot.advance(0.005);
  }
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_EQ(state.odom.stamp_ns, 1005 * kMs);
  // Noisy (5% slip, 1% odometry scale) and the wheels lag 0.05 s: about 0.475 m.
  EXPECT_NEAR(state.odom.x_m, 0.475, 0.08);
  EXPECT_NEAR(state.odom.linear_mps, 0.5, 0.08);
  const TruePose truth = rig.robot.true_pose();
  EXPECT_EQ(truth.stamp_ns, state.odom.stamp_ns);
  EXPECT_NEAR(truth.x_m - 1.0, state.odom.x_m, 0.05);  // close, not equal: odometry drifts
  EXPECT_NE(truth.x_m - 1.0, state.odom.x_m);
  EXPECT_FALSE(state.safety.any());
}

TEST(SimBackendLockstep, BumperIsSetWhileTheRobotPushesAWall) {
  LockstepRig rig;
  BaseState state;
  bool bumped = false;
  for (int k = 0; k < 2000 && !bumped; ++k) {  // 5 m to the east wall at 0.7 m/s
    rig.base.rt_send_twist({0.7, 0.0});
    rig.robot.advance(0.005);
    ASSERT_TRUE(rig.base.rt_read(state));
    bumped = state.safety.bumper;
  }
  ASSERT_TRUE(bumped);
  EXPECT_FALSE(state.safety.cliff);
  EXPECT_FALSE(state.safety.wheel_drop);
  EXPECT_NEAR(rig.robot.true_pose().x_m, 6.0 - 0.18, 0.02);
  rig.base.rt_send_twist({-0.3, 0.0});  // backing off clears it
  rig.robot.advance(0.005);
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_FALSE(state.safety.bumper);

  rig.robot.test_inject_safety({false, true, false});
  rig.robot.advance(0.005);
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_TRUE(state.safety.cliff);
  EXPECT_TRUE(state.safety.any());
}

TEST(SimBackendLockstep, StopDrivesWithZeroAndAStaleTwistIsNotObeyedAfterRestart) {
  LockstepRig rig;
  rig.base.rt_send_twist({0.5, 0.0});
  rig.robot.advance(0.5);
  rig.base.stop();
  rig.robot.advance(1.0);  // the wheels lag down to a standstill
  const double x_stopped = rig.robot.true_pose().x_m;
  rig.robot.advance(1.0);
  EXPECT_NEAR(rig.robot.true_pose().x_m, x_stopped, 1e-6);

  rig.base.start();  // the 0.5 m/s twist from the last session must not come back
  rig.robot.advance(1.0);
  EXPECT_NEAR(rig.robot.true_pose().x_m, x_stopped, 1e-6);
  BaseState state;
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_NEAR(state.odom.x_m, 0.0, 1e-6) << "start() resets the odometry";
}

TEST(SimBackendLockstep, TwistsOutsideRunningAreIgnoredAndCounted) {
  SimRobot robot(room(), lockstep(), 1);
  robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimBase base(robot);
  base.rt_send_twist({0.5, 0.0});
  base.open();
  base.rt_send_twist({0.5, 0.0});
  robot.advance(1.0);
  EXPECT_EQ(base.ignored_twists(), 2u);
  EXPECT_EQ(robot.true_pose().x_m, 1.0);
}

TEST(SimBackendLockstep, LifecycleErrorsSayWhatWentWrong) {
  SimRobot robot(room(), lockstep(), 1);
  SimBase base(robot);
  SimLidar lidar(robot);
  EXPECT_EQ(base.state(), DeviceState::kClosed);
  try {
    base.start();
    ADD_FAILURE() << "start() before open() did not throw";
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("sim base: start() called in state closed; call open() first"));
  }
  EXPECT_THROW(lidar.start(), HalError);
  base.open();
  EXPECT_EQ(base.state(), DeviceState::kOpen);
  EXPECT_THROW(base.open(), HalError);
  base.start();
  EXPECT_EQ(base.state(), DeviceState::kRunning);
  EXPECT_THROW(base.start(), HalError);
  base.stop();
  base.stop();  // legal in any state
  EXPECT_EQ(base.state(), DeviceState::kOpen);
  base.close();
  base.close();
  EXPECT_EQ(base.state(), DeviceState::kClosed);
  base.open();  // re-open after close
  EXPECT_EQ(base.state(), DeviceState::kOpen);
}

TEST(SimBackendLockstep, PausedPhysicsGoesStaleAndRecovers) {
  SimRobotParams p = lockstep();
  p.base_timeout_s = 0.1;
  p.lidar_timeout_s = 0.5;
  LockstepRig rig(p);
  rig.robot.advance(0.2);
  EXPECT_EQ(rig.base.state(), DeviceState::kRunning);
  EXPECT_EQ(rig.lidar.state(), DeviceState::kRunning);
  rig.robot.test_pause_physics(true);
  rig.robot.advance(0.2);  // the clock runs on, nothing is produced
  EXPECT_EQ(rig.base.state(), DeviceState::kStale);
  EXPECT_EQ(rig.lidar.state(), DeviceState::kRunning);  // within its 0.5 s
  rig.robot.advance(0.4);
  EXPECT_EQ(rig.lidar.state(), DeviceState::kStale);
  const std::uint64_t steps = rig.robot.steps();
  rig.robot.test_pause_physics(false);
  rig.robot.advance(0.1);
  EXPECT_EQ(rig.robot.steps(), steps + 20);  // the paused time is skipped, not replayed
  EXPECT_EQ(rig.base.state(), DeviceState::kRunning);
  EXPECT_EQ(rig.lidar.state(), DeviceState::kRunning);
}

TEST(SimBackendLockstep, AnInternalFaultIsLatchedAsFailed) {
  LockstepRig rig;
  rig.robot.advance(0.1);
  rig.robot.test_inject_fault();
  rig.robot.advance(0.1);
  EXPECT_TRUE(rig.robot.failed());
  EXPECT_STREQ(rig.robot.fault(), "injected fault");
  EXPECT_EQ(rig.base.state(), DeviceState::kFailed);
  EXPECT_EQ(rig.lidar.state(), DeviceState::kFailed);
  const std::uint64_t steps = rig.robot.steps();
  rig.robot.advance(0.1);
  EXPECT_EQ(rig.robot.steps(), steps) << "a failed robot produces nothing";
  rig.base.stop();
  rig.base.close();
  EXPECT_EQ(rig.base.state(), DeviceState::kClosed);
  try {
    rig.base.open();
    ADD_FAILURE() << "open() of a failed simulator did not throw";
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("injected fault"));
  }
}

std::vector<float> scripted_run(std::uint64_t seed) {
  LockstepRig rig(lockstep(), seed);
  std::vector<float> out;
  ScanSample scan;
  BaseState state;
  for (int k = 0; k < 300; ++k) {
    rig.base.rt_send_twist({0.3, 0.6 * std::sin(k * 0.02)});
    rig.robot.advance(0.005);
  }
  rig.lidar.rt_latest_scan(scan);
  rig.base.rt_read(state);
  out.assign(scan.ranges_m.begin(), scan.ranges_m.begin() + scan.beams);
  out.push_back(static_cast<float>(state.odom.x_m));
  out.push_back(static_cast<float>(rig.robot.true_pose().yaw_rad));
  return out;
}

TEST(SimBackendLockstep, DeterministicPerSeed) {
  const std::vector<float> a = scripted_run(5);
  ASSERT_EQ(a.size(), 362u);
  EXPECT_EQ(a, scripted_run(5));
  EXPECT_NE(a, scripted_run(6));
}

TEST(SimBackendLockstep, RtCallsDoNotAllocate) {
  LockstepRig rig;
  rig.robot.advance(0.2);
  ScanSample* scan = new ScanSample;  // 16 KB: off the stack
  BaseState state;
  std::uint64_t got = 0;
  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int k = 0; k < 10000; ++k) {
    rig.base.rt_send_twist({0.1, 0.1});
    got += rig.base.rt_read(state) ? 1 : 0;
    got += rig.lidar.rt_latest_scan(*scan) ? 1 : 0;
    got += rig.base.state() == DeviceState::kRunning ? 1 : 0;
    got += rig.robot.now_ns() > 0 ? 1 : 0;
  }
  const std::size_t after = cmn::testing::g_allocations_on_this_thread;
  EXPECT_EQ(after - before, 0u);
  EXPECT_EQ(got, 40000u);
  delete scan;
}

TEST(SimBackendLockstep, AdvanceIsForLockstepOnly) {
  SimRobot robot(room(), SimRobotParams{}, 1);
  EXPECT_THROW(robot.advance(0.1), HalError);
}

TEST(SimBackendLockstep, BadParamsThrowNamingTheKey) {
  struct Case {
    std::string key;
    std::function<void(SimRobotParams&)> spoil;
  };
  const std::vector<Case> cases = {
      {"physics_rate_hz", [](SimRobotParams& p) { p.physics_rate_hz = 1.0; }},
      {"lidar_rate_hz", [](SimRobotParams& p) { p.lidar_rate_hz = 500.0; }},
      {"time_scale", [](SimRobotParams& p) { p.time_scale = 0.0; }},
      {"base_timeout_s", [](SimRobotParams& p) { p.base_timeout_s = -1.0; }},
      {"lidar_timeout_s", [](SimRobotParams& p) { p.lidar_timeout_s = 0.0; }},
      {"twist_timeout_s", [](SimRobotParams& p) { p.twist_timeout_s = 1.0; }},
      {"twist_timeout_s", [](SimRobotParams& p) { p.twist_timeout_s = 0.0; }},
      {"world.lidar.beams", [](SimRobotParams& p) { p.world.lidar.beams = 4096; }},
      {"physics.wheel_lag_s", [](SimRobotParams& p) { p.world.physics.wheel_lag_s = -1.0; }},
      {"odometry.distance_scale_sigma",
       [](SimRobotParams& p) { p.odometry.distance_scale_sigma = -1.0; }},
  };
  for (const Case& c : cases) {
    SimRobotParams p;
    c.spoil(p);
    try {
      SimRobot robot(room(), p, 1);
      ADD_FAILURE() << "no throw for " << c.key;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(c.key));
    }
  }
}

// --- the deadman (hal/devices.hpp: the base stops when no twist arrives within its timeout).

// 100 Hz twists for 1 s of sim time, then the control thread dies: the twist lapses after the
// timeout on the sim clock and the robot comes to rest. Deterministic in lockstep.
TEST(SimBackendDeadman, LockstepTheBaseStopsWhenTwistsStopComing) {
  LockstepRig rig;  // 200 Hz physics, the default 0.1 s twist timeout
  BaseState state;
  for (int k = 0; k < 100; ++k) {  // the last twist is sent at 0.99 s
    rig.base.rt_send_twist({0.5, 0.0});
    rig.robot.advance(0.01);
  }
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_NEAR(state.odom.linear_mps, 0.5, 0.05) << "twists at 100 Hz never lapse";
  EXPECT_EQ(rig.base.deadman_trips(), 0u);
  EXPECT_EQ(rig.base.twist_timeout_s(), kDefaultTwistTimeoutS);
  const double x_at_last_twist = rig.robot.true_pose().x_m;
  rig.robot.advance(0.09);  // 1.09 s: the last twist is 0.1 s old and still stands
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_NEAR(state.odom.linear_mps, 0.5, 0.05);
  AppliedTwist applied = rig.robot.applied_twist();
  EXPECT_EQ(applied.stamp_ns, 1090 * kMs);
  EXPECT_EQ(applied.twist, (Twist{0.5, 0.0}));
  EXPECT_EQ(applied.sent_ns, 990 * kMs);
  EXPECT_FALSE(applied.lapsed);
  rig.robot.advance(0.005);  // the step ending at 1.095 s finds it 0.105 s old: zero
  applied = rig.robot.applied_twist();
  EXPECT_EQ(applied.twist, Twist{});
  EXPECT_TRUE(applied.lapsed);
  EXPECT_EQ(rig.base.deadman_trips(), 1u);
  EXPECT_EQ(rig.robot.last_deadman_trip_ns(), 1095 * kMs);
  rig.robot.advance(0.5);  // past five wheel time constants
  EXPECT_EQ(rig.base.deadman_trips(), 1u) << "one lapse, one trip";
  ASSERT_TRUE(rig.base.rt_read(state));
  EXPECT_NEAR(state.odom.linear_mps, 0.0, 0.01);
  const double x_rest = rig.robot.true_pose().x_m;
  rig.robot.advance(1.0);
  // At rest: the wheels' first-order lag leaves only a vanishing creep.
  EXPECT_NEAR(rig.robot.true_pose().x_m, x_rest, 1e-3) << "at rest";
  // Under the twist for 0.1 s, then coasting down the wheel lag (0.05 s): ~0.075 m at 0.5 m/s.
  EXPECT_NEAR(x_rest - x_at_last_twist, 0.075, 0.02);

  rig.base.rt_send_twist({0.5, 0.0});  // not latched: the next twist drives again
  rig.robot.advance(0.05);
  EXPECT_EQ(rig.robot.applied_twist().twist, (Twist{0.5, 0.0}));
  EXPECT_GT(rig.robot.true_pose().x_m, x_rest);
}

// A stop, a zero twist that lapses, or a twist of the last session is no deadman trip.
TEST(SimBackendDeadman, OnlyALapsedMovingTwistIsATrip) {
  SimRobotParams p = lockstep();
  p.twist_timeout_s = 0.05;
  LockstepRig rig(p);
  rig.base.rt_send_twist({0.0, 0.0});
  rig.robot.advance(1.0);
  rig.base.rt_send_twist({0.3, 0.0});
  rig.base.stop();
  rig.robot.advance(1.0);
  rig.base.start();
  rig.robot.advance(1.0);
  EXPECT_EQ(rig.base.deadman_trips(), 0u);
  rig.base.rt_send_twist({0.0, 0.4});  // a pure turn lapses: a trip
  rig.robot.advance(0.1);
  EXPECT_EQ(rig.base.deadman_trips(), 1u);
  EXPECT_DOUBLE_EQ(rig.base.twist_timeout_s(), 0.05);
}

// A contended read must never hand the control loop a torn scan: a writer hammers scans whose
// every beam equals the scan's number, and each read either fails leaving `out` exactly as it
// was, or yields one whole scan. (The control loop keeps using `out` after a failed read.)
TEST(SimBackendLidar, AContendedReadNeverWritesATornScanIntoOut) {
#if defined(__SANITIZE_THREAD__)
  constexpr int kReads = 2'000;  // every word access is instrumented
#else
  constexpr int kReads = 50'000;
#endif
  LockstepRig rig;  // lockstep: no physics thread, the writer below is the only scan writer
  const auto consistent = [](const ScanSample& s) {
    const auto n = static_cast<float>(s.stamp_ns);
    if (s.beams != kMaxScanBeams) return false;
    for (std::size_t i = 0; i < kMaxScanBeams; ++i) {
      if (s.ranges_m[i] != n || s.angles_rad[i] != n) return false;
    }
    return true;
  };
  auto first = std::make_unique<ScanSample>();
  first->stamp_ns = 1;
  first->beams = kMaxScanBeams;
  first->ranges_m.fill(1.0f);
  first->angles_rad.fill(1.0f);
  rig.robot.test_publish_scan(*first);
  auto out = std::make_unique<ScanSample>();
  auto before = std::make_unique<ScanSample>();
  ASSERT_TRUE(rig.lidar.rt_latest_scan(*out));  // before the writer starts: never contended

  std::atomic<bool> stop{false};
  std::thread writer([&] {
    auto s = std::make_unique<ScanSample>();
    s->beams = kMaxScanBeams;
    for (TimeNs n = 2; !stop.load(std::memory_order_relaxed); ++n) {
      s->stamp_ns = n % (1 << 24);  // floats hold every integer below 2^24 exactly
      s->ranges_m.fill(static_cast<float>(s->stamp_ns));
      s->angles_rad.fill(static_cast<float>(s->stamp_ns));
      rig.robot.test_publish_scan(*s);
    }
  });
  int torn_got = 0, torn_failed = 0, failed = 0;
  for (int k = 0; k < kReads; ++k) {
    *before = *out;
    if (rig.lidar.rt_latest_scan(*out)) {
      torn_got += consistent(*out) ? 0 : 1;
    } else {
      ++failed;
      torn_failed += std::memcmp(before.get(), out.get(), sizeof(ScanSample)) == 0 ? 0 : 1;
    }
  }
  stop.store(true, std::memory_order_relaxed);
  writer.join();
  EXPECT_EQ(torn_got, 0) << "a read that succeeded returned a torn scan";
  EXPECT_EQ(torn_failed, 0) << "of " << failed << " failed reads, these left a torn scan in out";
  EXPECT_EQ(rig.lidar.contended_reads(), static_cast<std::uint64_t>(failed));
  RecordProperty("failed_reads", failed);
}

// --- threaded: generous timeouts on the outcome, never on how fast it came.

// Waits (polling) until `done` holds, at most `limit` of wall time; true if it did.
bool eventually(const std::function<bool()>& done,
                std::chrono::seconds limit = std::chrono::seconds(30)) {
  const auto give_up = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > give_up) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

SimRobotParams threaded_fast() {
  SimRobotParams p;
  p.mode = SimMode::kThreaded;
  p.time_scale = 20.0;
  p.physics_rate_hz = 100.0;
  p.base_timeout_s = 2.0;  // sim seconds: 0.1 s of wall time at 20x
  p.lidar_timeout_s = 4.0;
  return p;
}

TEST(SimBackendThreaded, DeliversSamplesAndObeysTwists) {
  auto robot = std::make_unique<SimRobot>(room(), threaded_fast(), 3);
  robot->set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimBase base(*robot);
  SimLidar lidar(*robot);
  base.open();
  lidar.open();
  lidar.start();
  base.start();
  auto scan = std::make_unique<ScanSample>();
  BaseState state;
  // The control thread's side: send a twist, read back odometry, until the robot moved 0.5 m.
  std::thread control([&] {
    eventually([&] {
      base.rt_send_twist({0.5, 0.0});
      return base.rt_read(state) && state.odom.x_m > 0.5;
    });
  });
  control.join();
  EXPECT_GT(state.odom.x_m, 0.5);
  EXPECT_GT(robot->true_pose().x_m, 1.4);
  ASSERT_TRUE(eventually([&] { return robot->scans() >= 3; }));
  // A read that overlaps the physics writing a scan fails (and leaves `out` alone): retry.
  ASSERT_TRUE(eventually([&] { return lidar.rt_latest_scan(*scan); }));
  EXPECT_EQ(scan->beams, 360u);
  EXPECT_GT(scan->stamp_ns, 0);
  EXPECT_LE(scan->stamp_ns, robot->now_ns());
  const TimeNs first = scan->stamp_ns;
  ASSERT_TRUE(eventually([&] { return lidar.rt_latest_scan(*scan) && scan->stamp_ns > first; }));
  EXPECT_EQ((scan->stamp_ns - first) % (10 * kMs), 0) << "scans fall on physics steps";
  base.stop();
  lidar.stop();
  // Stopped: the world stands still and may be read.
  const double x = robot->true_pose().x_m;
  EXPECT_NO_THROW(robot->world());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(robot->true_pose().x_m, x);
  base.close();
  lidar.close();
}

TEST(SimBackendThreaded, GoesStaleWhenPausedAndRecovers) {
  SimRobot robot(room(), threaded_fast(), 4);
  robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimBase base(robot);
  SimLidar lidar(robot);
  base.open();
  lidar.open();
  base.start();
  lidar.start();
  ASSERT_TRUE(eventually([&] { return robot.scans() >= 1; }));
  robot.test_pause_physics(true);
  EXPECT_TRUE(eventually([&] { return base.state() == DeviceState::kStale; }));
  EXPECT_TRUE(eventually([&] { return lidar.state() == DeviceState::kStale; }));
  robot.test_pause_physics(false);
  EXPECT_TRUE(eventually([&] { return base.state() == DeviceState::kRunning; }));
  EXPECT_TRUE(eventually([&] { return lidar.state() == DeviceState::kRunning; }));
  robot.test_inject_fault();
  EXPECT_TRUE(eventually([&] { return base.state() == DeviceState::kFailed; }));
  EXPECT_EQ(lidar.state(), DeviceState::kFailed);
  base.close();
  lidar.close();
}

TEST(SimBackendThreaded, RestartsAfterStopAndRefusesLockstepCalls) {
  SimRobot robot(room(), threaded_fast(), 5);
  robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimLidar lidar(robot);
  lidar.open();
  for (int run = 0; run < 2; ++run) {
    const std::uint64_t scans = robot.scans();
    lidar.start();
    EXPECT_THROW(robot.set_true_pose(Pose2(2.0, 1.5, 0.0)), HalError);
    EXPECT_THROW(robot.world(), HalError);
    EXPECT_TRUE(eventually([&] { return robot.scans() > scans; }));
    lidar.stop();
  }
  EXPECT_NO_THROW(robot.set_true_pose(Pose2(2.0, 1.5, 0.0)));
}

// A thread sends twists at 100 Hz to a running SimRobot, then stops (a dead control thread):
// the robot comes to rest within the timeout's distance. Asserts sim-clock outcomes only.
TEST(SimBackendDeadman, ThreadedTheBaseStopsWhenTheControlThreadDies) {
  SimRobotParams p;
  p.mode = SimMode::kThreaded;
  p.base_timeout_s = 1.0;
  SimRobot robot(room(), p, 7);
  robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimBase base(robot);
  base.open();
  base.start();
  double x_at_last_twist = 0.0;
  std::thread control([&] {  // 0.3 s of sim time at 100 Hz (time_scale 1: sim = CLOCK_MONOTONIC)
    const TimeNs until = robot.now_ns() + 300 * kMs;
    while (robot.now_ns() < until) {
      base.rt_send_twist({0.5, 0.0});
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    base.rt_send_twist({0.5, 0.0});
    x_at_last_twist = robot.true_pose().x_m;  // as of the latest step, at most one step ago
  });
  control.join();
  const TimeNs died_ns = robot.now_ns();
  // Generous: 1 s of sim time is ten timeouts and twenty wheel time constants.
  ASSERT_TRUE(eventually([&] { return robot.now_ns() > died_ns + 1000 * kMs; }));
  const TruePose rest = robot.true_pose();
  ASSERT_TRUE(eventually([&] { return robot.true_pose().stamp_ns > rest.stamp_ns + 100 * kMs; }));
  EXPECT_NEAR(robot.true_pose().x_m, rest.x_m, 1e-3) << "at rest";
  BaseState state;
  ASSERT_TRUE(eventually([&] { return base.rt_read(state); }));  // retried if contended
  EXPECT_NEAR(state.odom.linear_mps, 0.0, 0.01);
  const AppliedTwist applied = robot.applied_twist();
  EXPECT_EQ(applied.twist, Twist{}) << "the commanded speed is zero";
  EXPECT_TRUE(applied.lapsed);
  EXPECT_GE(base.deadman_trips(), 1u);
  // The latest trip is of the last twist, found lapsed after the timeout on the sim clock.
  EXPECT_GT(robot.last_deadman_trip_ns(), applied.sent_ns + 100 * kMs);
  // At most the timeout plus two steps under the twist, then the wheel lag's coast (0.025 m);
  // a late physics thread skips time, it does not drive it.
  EXPECT_LT(rest.x_m - x_at_last_twist, 0.5 * (0.1 + 0.01) + 0.025 + 0.02);
  base.close();
}

TEST(SimBackendThreaded, RtCallsDoNotAllocate) {
  SimRobot robot(room(), threaded_fast(), 6);
  robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  SimBase base(robot);
  SimLidar lidar(robot);
  base.open();
  lidar.open();
  base.start();
  lidar.start();
  ASSERT_TRUE(eventually([&] { return robot.scans() >= 1; }));
  auto scan = std::make_unique<ScanSample>();
  BaseState state;
  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int k = 0; k < 5000; ++k) {
    base.rt_send_twist({0.0, 0.2});
    base.rt_read(state);
    lidar.rt_latest_scan(*scan);
    (void)base.state();
  }
  EXPECT_EQ(cmn::testing::g_allocations_on_this_thread - before, 0u);
  base.close();
  lidar.close();
}

}  // namespace
}  // namespace cmn::hal::sim

namespace cmn::hal::sim {
namespace {

// SimDepth (issue 13): a Z16 frame of the robot's true pose, its geometry, staleness and blinding.
TEST(SimBackendDepth, RendersTheTruePoseAndGoesStaleWhenBlind) {
  LockstepRig rig;
  SimDepth depth(rig.robot, decimated_d435(0.3), 5, 0.5);
  DepthFrameSample frame;
  EXPECT_FALSE(depth.latest_depth(frame));  // not started
  EXPECT_THROW(depth.start(), HalError);     // before open
  depth.open();
  depth.start();
  EXPECT_EQ(depth.state(), DeviceState::kRunning);
  rig.robot.advance(0.1);
  ASSERT_TRUE(depth.latest_depth(frame));
  const DepthGeometry g = depth.geometry();
  EXPECT_EQ(frame.width_px, 212);
  EXPECT_EQ(frame.height_px, 120);
  EXPECT_EQ(g.width_px, frame.width_px);
  EXPECT_EQ(g.height_px, frame.height_px);
  EXPECT_EQ(frame.stride_bytes, 424u);
  EXPECT_EQ(frame.z16.size(), 424u * 120u);
  EXPECT_EQ(frame.stamp_ns, rig.robot.true_pose().stamp_ns);
  EXPECT_DOUBLE_EQ(g.mount.z_m, 0.3);
  EXPECT_NEAR(g.intrinsics.fx_px, 424.2 / 4, 1e-9);
  // The robot at x = 1 m facing east in a 6 m room: the wall 5 m ahead is past the camera's 3.5 m,
  // so the centre pixel has no depth; turned to face the north wall 1.5 m away, it reads ~1.5 m.
  EXPECT_EQ(frame.view().at(106, 60), 0);
  rig.robot.set_true_pose(Pose2(1.0, 1.5, std::numbers::pi / 2));
  ASSERT_TRUE(depth.latest_depth(frame));
  EXPECT_NEAR(frame.view().at(106, 60) * g.depth_units_m, 1.5, 0.1);

  depth.test_blind(true);
  EXPECT_FALSE(depth.latest_depth(frame));
  rig.robot.advance(0.6);  // past the camera's 0.5 s without a frame
  EXPECT_EQ(depth.state(), DeviceState::kStale);
  EXPECT_THAT(depth.fault(), HasSubstr("no frame"));
  depth.test_blind(false);
  EXPECT_EQ(depth.state(), DeviceState::kRunning);
  rig.robot.test_pause_physics(true);
  rig.robot.advance(0.6);
  EXPECT_EQ(depth.state(), DeviceState::kStale);  // the simulator stopped stepping
  depth.close();
  EXPECT_EQ(depth.state(), DeviceState::kClosed);
  EXPECT_FALSE(depth.latest_depth(frame));
}

// SimColor (issue 13's RGB model): the same camera's colour image of the true pose, and the same
// lifecycle, staleness and blinding as SimDepth.
TEST(SimBackendColor, RendersTheTruePoseAndGoesStaleWhenBlind) {
  LockstepRig rig;
  SimColor color(rig.robot, decimated_d435(0.6), 0.5);
  ColorImage image;
  EXPECT_FALSE(color.latest_image(image));  // not started
  EXPECT_THROW(color.start(), HalError);     // before open
  color.open();
  color.start();
  EXPECT_EQ(color.state(), DeviceState::kRunning);
  EXPECT_EQ(color.name(), "sim colour camera");
  rig.robot.advance(0.1);
  ASSERT_TRUE(color.latest_image(image));
  EXPECT_EQ(image.width_px, 212);
  EXPECT_EQ(image.height_px, 120);
  EXPECT_EQ(image.rgb.size(), 3u * 212u * 120u);
  EXPECT_EQ(image.stamp_ns, rig.robot.true_pose().stamp_ns);
  // Facing the north wall 1.5 m away the image's centre is the wall; facing east, 5 m of room
  // (past the 3.5 m rendered) is the far room, darker.
  rig.robot.set_true_pose(Pose2(1.0, 1.5, std::numbers::pi / 2));
  ASSERT_TRUE(color.latest_image(image));
  const std::size_t centre = 3 * (60 * 212 + 106);
  const int near_wall = image.rgb[centre];
  rig.robot.set_true_pose(Pose2(1.0, 1.5, 0.0));
  ASSERT_TRUE(color.latest_image(image));
  EXPECT_GT(near_wall, image.rgb[centre] + 40);
  color.test_blind(true);
  EXPECT_FALSE(color.latest_image(image));
  rig.robot.advance(0.6);
  EXPECT_EQ(color.state(), DeviceState::kStale);
  EXPECT_THAT(color.fault(), HasSubstr("no frame"));
  color.close();
  EXPECT_EQ(color.state(), DeviceState::kClosed);
}

}  // namespace
}  // namespace cmn::hal::sim
