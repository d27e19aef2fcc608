// The watchdog supervisor, stepped by hand (no clock), and once on its thread with generous
// timeouts that only guard against a hang.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "daemon/notify/supervisor.hpp"
#include "tests/support/notify_socket.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

using namespace std::chrono_literals;

class SupervisorTest : public ::testing::Test {
 protected:
  testing::TempDir dir_{"cmn_supervisor"};
  testing::NotifySocket socket_{(dir_ / "notify.sock").string()};
  Notifier notifier_{socket_.address()};
  std::atomic<std::uint64_t> heartbeat_{7};
  std::atomic<bool> alive_{true};
  Supervisor supervisor_{notifier_, heartbeat_, [this] { return alive_.load(); }, 200ms};
};

TEST_F(SupervisorTest, PingsWhileTheHeartbeatAdvances) {
  for (int i = 0; i < 3; ++i) {
    heartbeat_ += 10;
    EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kHealthy);
    EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  }
  EXPECT_EQ(socket_.pending(), std::nullopt);
}

TEST_F(SupervisorTest, AHungWorkerHaltsTheRobotAndStopsThePings) {
  std::atomic<std::uint64_t> worker_beat{3};
  int halted = 0;
  supervisor_.watch_worker(worker_beat, 2, [&] { ++halted; });
  for (int i = 0; i < 3; ++i) {  // the worker beats, or stands still within its allowance
    heartbeat_ += 1;
    if (i == 0) worker_beat += 1;
    EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kHealthy);
    EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  }
  heartbeat_ += 1;  // the control loop runs on; the worker has stood still for three checks
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kWorkerHung);
  EXPECT_EQ(halted, 1);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog withheld, robot halted: worker heartbeat stuck at 4");
  // Latched: a worker that hung is not trusted again, and the halt is called once.
  worker_beat += 5;
  heartbeat_ += 1;
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kWorkerHung);
  EXPECT_EQ(halted, 1);
  EXPECT_EQ(socket_.pending(), std::nullopt);
}

TEST_F(SupervisorTest, TheFirstCheckNeedsABeatSinceConstruction) {
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kLoopFrozen);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog withheld: control loop heartbeat stuck at 7");
  EXPECT_EQ(socket_.pending(), std::nullopt);
}

TEST_F(SupervisorTest, AFrozenLoopStopsThePingsUntilItBeatsAgain) {
  ++heartbeat_;
  supervisor_.check_once();
  EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  // Frozen: no ping, and the reason once, not on every check.
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kLoopFrozen);
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kLoopFrozen);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog withheld: control loop heartbeat stuck at 8");
  EXPECT_EQ(socket_.pending(), std::nullopt);
  // Beating again: say so, and ping.
  ++heartbeat_;
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kHealthy);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog: control loop and devices alive, pinging again");
  EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  ++heartbeat_;
  supervisor_.check_once();
  EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
  EXPECT_EQ(socket_.pending(), std::nullopt);
}

TEST_F(SupervisorTest, DeadDevicesStopThePings) {
  alive_ = false;
  ++heartbeat_;
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kDevicesDown);
  ++heartbeat_;
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kDevicesDown);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog withheld: a device is not alive");
  EXPECT_EQ(socket_.pending(), std::nullopt);
  alive_ = true;
  ++heartbeat_;
  EXPECT_EQ(supervisor_.check_once(), SupervisorVerdict::kHealthy);
  EXPECT_EQ(socket_.receive(), "STATUS=watchdog: control loop and devices alive, pinging again");
  EXPECT_EQ(socket_.receive(), "WATCHDOG=1");
}

TEST(Supervisor, WithoutNotifySocketChecksStillRun) {
  const Notifier disabled("");
  std::atomic<std::uint64_t> heartbeat{0};
  Supervisor s(disabled, heartbeat, [] { return true; }, 100ms);
  ++heartbeat;
  EXPECT_EQ(s.check_once(), SupervisorVerdict::kHealthy);
  EXPECT_EQ(s.check_once(), SupervisorVerdict::kLoopFrozen);
}

// Reads messages until `wanted` (true) or silence (false).
bool receive_until(testing::NotifySocket& socket, const std::string& wanted) {
  for (int i = 0; i < 1000; ++i) {
    const std::optional<std::string> m = socket.receive();
    if (!m) return false;
    if (*m == wanted) return true;
  }
  return false;
}

// The thread: pings while a fake control loop beats, withholds once it freezes, resumes after.
TEST_F(SupervisorTest, ThreadPingsOnlyWhileTheLoopBeats) {
  testing::NotifySocket socket((dir_ / "threaded.sock").string());
  const Notifier notifier(socket.address());
  std::atomic<std::uint64_t> heartbeat{0};
  std::atomic<bool> beating{true};
  std::atomic<bool> paused{false};  // the loop saw beating == false: no beat after this
  std::atomic<bool> quit{false};
  std::thread loop([&] {
    while (!quit) {
      if (beating) ++heartbeat;
      else paused = true;
      std::this_thread::sleep_for(1ms);
    }
  });
  Supervisor s(notifier, heartbeat, [] { return true; }, 20ms);
  s.start();
  EXPECT_THROW(s.start(), std::logic_error);

  // A loaded machine may deschedule the fake loop for a period before its first beat: a withheld /
  // resumed pair may come first, but a ping must come.
  EXPECT_TRUE(receive_until(socket, "WATCHDOG=1"));
  beating = false;
  for (int i = 0; i < 10000 && !paused; ++i) std::this_thread::sleep_for(1ms);
  ASSERT_TRUE(paused);
  // The counter is final now. Messages from before the freeze may still be queued (pings, even a
  // withheld / resumed pair if the fake loop was descheduled); the notice naming the final count
  // must come, and nothing after it.
  const std::string frozen = "STATUS=watchdog withheld: control loop heartbeat stuck at " + std::to_string(heartbeat.load());
  std::optional<std::string> m;
  while ((m = socket.receive()) && *m != frozen) {
  }
  ASSERT_EQ(m, frozen);
  EXPECT_EQ(socket.receive(200ms), std::nullopt);  // ten periods without a ping

  beating = true;
  EXPECT_EQ(socket.receive(), "STATUS=watchdog: control loop and devices alive, pinging again");
  EXPECT_TRUE(receive_until(socket, "WATCHDOG=1"));
  s.stop();
  s.stop();
  quit = true;
  loop.join();
}

}  // namespace
}  // namespace cmn
