// cmnd as a user runs it: on the simulator, started as systemd would (NOTIFY_SOCKET), driven over
// its status socket to a goal, stopped with SIGTERM.

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <vector>
#include <fstream>
#include <sstream>
#include <thread>

#include "tests/support/emulation.hpp"
#include "tests/support/onnx_models.hpp"
#include "tests/support/line_client.hpp"
#include "tests/support/notify_socket.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

const std::filesystem::path kCmnd = std::filesystem::path(CMN_BIN_DIR) / "cmnd";
const std::filesystem::path kMaps = std::filesystem::path(CMN_SOURCE_DIR) / "configs" / "maps";

// The demo's robot and maps, faster than real time, with the socket in `dir`.
// Simulated seconds per wall-clock second. The simulated robot's loops run on wall-clock periods
// (1 ms at x10), and while the daemon thinks the simulated clock runs on: on a slow or loaded
// machine (CI's once ran the suite three times slower than this one) x10 starved the control loop
// and turned the localizer's seconds into simulated minutes, which tests the machine, not the
// daemon. x5 also under the sanitizers, where it has held since stop 18.
constexpr double kTimeScale = 5.0;
constexpr int kStatusPolls = 4500;  // the wall-clock guard: 7.5 minutes at 10 Hz (ctest stops at 10)

// known_scale false: the robot is not told the map's 0.4 m cells (map.scale estimate, the default).
std::string sim_config(const std::filesystem::path& dir, double time_scale, int seed, bool known_scale = true) {
  std::ostringstream y;
  y << "hal:\n  kind: sim\n  sim:\n"
    << "    world: " << (kMaps / "aws_small_house.yaml").string() << "\n"
    << "    registration: " << (kMaps / "aws_small_house_0.4m.reg.yaml").string() << "\n"
    << "    time_scale: " << time_scale << "\n    seed: " << seed << "\n"
    << "map:\n  coarse: " << (kMaps / "aws_small_house_0.4m.cmap").string() << "\n"
    << (known_scale ? "  cell_size_hint_m: 0.4\n  scale: known\n" : "")
    << "status:\n  socket: " << (dir / "cmnd.sock").string() << "\n  group: \"\"\n";  // owner-only motion
  return y.str();
}

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

// cmnd started in the background with NOTIFY_SOCKET set; killed if the test ends early.
class Daemon {
 public:
  Daemon(const std::filesystem::path& config, const std::string& notify_socket, const std::filesystem::path& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setenv("NOTIFY_SOCKET", notify_socket.c_str(), 1);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      ::execl(kCmnd.c_str(), "cmnd", "--config", config.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  // SIGTERM, then the exit status (-1 if it did not exit within the guard).
  int terminate() { return testing::terminate_child(pid_); }

 private:
  pid_t pid_ = -1;
};

// Everything cmnd sends to its NOTIFY_SOCKET, read as it arrives (a datagram socket's queue is
// short, and an unread queue full of WATCHDOG=1 would make the daemon's later sends fail).
class NotifyLog {
 public:
  explicit NotifyLog(const std::string& address) : socket_(address), reader_([this] { read(); }) {}
  ~NotifyLog() {
    done_ = true;
    reader_.join();
  }
  // Waits up to 60 s for a message equal to or starting with `prefix`.
  bool wait_for(const std::string& prefix) {
    for (int i = 0; i < 600; ++i) {
      {
        std::lock_guard lock(mutex_);
        for (const std::string& m : messages_)
          if (m.rfind(prefix, 0) == 0) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  std::string all() {
    std::lock_guard lock(mutex_);
    std::string s;
    for (const std::string& m : messages_) s += m + "\n";
    return s;
  }

 private:
  void read() {
    while (!done_) {
      if (std::optional<std::string> m = socket_.receive(std::chrono::milliseconds(50))) {
        std::lock_guard lock(mutex_);
        messages_.push_back(std::move(*m));
      }
    }
  }
  testing::NotifySocket socket_;
  std::atomic<bool> done_{false};
  std::mutex mutex_;
  std::vector<std::string> messages_;
  std::thread reader_;
};

// The drive is over: arrived, or stopped by a latched fault (an e-stop). A stop without a latch is
// the loop failing closed on a device gone stale for a moment (a starved machine under the
// sanitizers starves the simulator's threads too); the daemon drives on once the data is fresh.
bool drive_over(const nlohmann::json& status) {
  const std::string mode = status["status"]["mode"].get<std::string>();
  return mode == "arrived" || (mode == "stopped" && status["status"]["faults"]["latched"].get<bool>());
}

// The robot is not told the map's scale: cmnd estimates it with the same bank cmn-sim measures.
TEST(CmndIntegration, ReachesAGoalOnTheSimulatorAndStopsOnSigterm) {
  testing::TempDir dir("cmnd-it");
  write(dir / "sim.yaml", sim_config(dir.path(), kTimeScale, 7, false));
  NotifyLog notify((dir / "notify").string());
  Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
  ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");

  testing::LineClient client(dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());
  const nlohmann::json goal = client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}});
  ASSERT_TRUE(goal["ok"].get<bool>()) << goal.dump();
  EXPECT_FALSE(client.call({{"cmd", "goal"}, {"row", 0}, {"col", 0}})["ok"].get<bool>()) << "a wall is no goal";
  ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}})["ok"].get<bool>());

  // Up to 7.5 minutes of wall clock to localize and arrive (about 25 s here at x5).
  std::string mode;
  nlohmann::json status;
  for (int i = 0; i < kStatusPolls && !(status.contains("status") && drive_over(status)); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = client.call({{"cmd", "status"}});
    ASSERT_TRUE(status["ok"].get<bool>()) << status.dump();
    mode = status["status"]["mode"].get<std::string>();
  }
  ASSERT_EQ(mode, "arrived") << status.dump() << "\n" << testing::slurp(dir / "cmnd.log");
  const nlohmann::json metrics = client.call({{"cmd", "metrics"}});
  const auto& cell = metrics["metrics"]["sim_truth"]["cell"];
  EXPECT_LE(std::abs(cell[0].get<int>() - 10), 1) << metrics.dump();
  EXPECT_LE(std::abs(cell[1].get<int>() - 20), 1) << metrics.dump();
  EXPECT_GT(metrics["metrics"]["loop"]["iterations"].get<int>(), 100);
  const nlohmann::json& scale = status["status"]["scale"];
  ASSERT_TRUE(scale["estimated"].get<bool>()) << scale.dump();
  // The bundled map records a nominal 0.4 m: a prior only, searched from 0.2 to 0.8 m.
  EXPECT_EQ(scale["layers"].get<int>(), 11) << "0.2-0.8 m per cell at ratio 1.15";
  for (int axis = 0; axis < 2; ++axis)
    EXPECT_NEAR(scale["m_per_cell"][axis].get<double>(), 0.4, 0.4 * 0.15) << "the map's cells are 0.4 m: " << scale.dump();
  EXPECT_THAT(testing::slurp(dir / "cmnd.log"),
              ::testing::HasSubstr("the map's scale is estimated around its own nominal cell size of 0.4"));

  // Relocalize forgets the confident belief: the robot is lost again and sets off anew.
  const double settled = status["status"]["entropy_nats"].get<double>();
  ASSERT_TRUE(client.call({{"cmd", "relocalize"}})["ok"].get<bool>());
  for (int i = 0; i < 100 && mode == "arrived"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = client.call({{"cmd", "status"}});
    mode = status["status"]["mode"].get<std::string>();
  }
  EXPECT_NE(mode, "arrived");
  EXPECT_GT(status["status"]["entropy_nats"].get<double>(), settled + 2.0) << status.dump();
  client.close();

  EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
  EXPECT_TRUE(notify.wait_for("STOPPING=1")) << notify.all();
  EXPECT_TRUE(notify.wait_for("STATUS=exploring")) << notify.all();  // progress lines for systemctl status
}

// navigation.mode continuous: the particle filter and path tracking drive the same simulated
// robot with timed twists; status carries the pose with its covariance.
TEST(CmndIntegration, ContinuousModeReachesAGoalOnTwists) {
  // 20 000 particles a twist period of 40 ms wall-clock (0.2 s at x5): under qemu the filter's
  // updates overrun it, the simulated robot drives on stale estimates, and a relocalization
  // outlasts the worker's 5 s hang guard. The discrete drive above runs under emulation.
  CMN_SKIP_UNDER_EMULATION("the particle filter cannot keep x5 simulated time under qemu-user");
  testing::TempDir dir("cmnd-cont");
  write(dir / "sim.yaml", sim_config(dir.path(), kTimeScale, 7, true) +
                              "navigation:\n  mode: continuous\n  continuous:\n    max_particles: 20000\n");
  NotifyLog notify((dir / "notify").string());
  Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
  ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");
  testing::LineClient client(dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}})["ok"].get<bool>());
  std::string mode;
  nlohmann::json status;
  bool twisted = false, had_pose = false;
  for (int i = 0; i < kStatusPolls && !(status.contains("status") && drive_over(status)); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = client.call({{"cmd", "status"}});
    ASSERT_TRUE(status["ok"].get<bool>()) << status.dump();
    mode = status["status"]["mode"].get<std::string>();
    twisted = twisted || status["status"]["last_command"]["name"] == "twist";
    if (status["status"].contains("pose")) {
      had_pose = true;
      EXPECT_GT(status["status"]["pose"]["particles"].get<int>(), 0);
    }
  }
  ASSERT_EQ(mode, "arrived") << status.dump() << "\n" << testing::slurp(dir / "cmnd.log");
  EXPECT_TRUE(twisted);
  EXPECT_TRUE(had_pose);
  const nlohmann::json metrics = client.call({{"cmd", "metrics"}});
  const auto& cell = metrics["metrics"]["sim_truth"]["cell"];
  EXPECT_LE(std::abs(cell[0].get<int>() - 10), 1) << metrics.dump();
  EXPECT_LE(std::abs(cell[1].get<int>() - 20), 1) << metrics.dump();
  EXPECT_THAT(testing::slurp(dir / "cmnd.log"), ::testing::HasSubstr("navigation: continuous"));
  client.close();
  EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
}

// Polls status until `pred` holds (guard: 30 s); returns the last status.
template <class Pred>
nlohmann::json poll_until(testing::LineClient& client, Pred pred) {
  nlohmann::json s;
  for (int i = 0; i < 300; ++i) {
    s = client.call({{"cmd", "status"}})["status"];
    if (pred(s)) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return s;
}

// perception fused on the simulated depth camera (issue 13): the first measurement is a panorama
// of four depth views, and status says so. (The drive to the goal takes minutes of wall clock at
// four pivots a measurement; `cmnd --config ... --goal 10 20 --exit-when-arrived` with this config
// arrives, docs/accuracy.md §7.)
// `cfg` (sim_config's) with `keys` added to its hal.sim section.
std::string with_sim_keys(std::string cfg, const std::string& keys) {
  cfg.insert(cfg.find("  sim:\n") + std::string("  sim:\n").size(), keys);
  return cfg;
}

// Status until an iteration has measured a full four-view panorama (or the polls run out).
nlohmann::json poll_for_a_panorama(testing::LineClient& client) {
  nlohmann::json s;
  for (int i = 0; i < kStatusPolls / 5; ++i) {
    s = client.call({{"cmd", "status"}})["status"];
    if (s["perception"]["views"] == 4 && s["iteration"].get<int>() >= 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return s;
}

TEST(CmndIntegration, FusedPerceptionMeasuresADepthPanoramaOnTheSimulator) {
  testing::TempDir dir("cmnd-fused");
  const std::string cfg = with_sim_keys(sim_config(dir.path(), kTimeScale, 7), "    depth_camera: true\n    invisible_fraction: 0.5\n");
  write(dir / "sim.yaml", cfg + "perception:\n  mode: fused\n");
  NotifyLog notify((dir / "notify").string());
  Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
  ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");
  testing::LineClient client(dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}})["ok"].get<bool>());
  const nlohmann::json s = poll_for_a_panorama(client);
  EXPECT_EQ(s["perception"]["mode"], "fused") << s.dump();
  EXPECT_EQ(s["perception"]["using"], "fused") << s.dump();
  EXPECT_EQ(s["perception"]["views"], 4) << s.dump() << "\n" << testing::slurp(dir / "cmnd.log");
  EXPECT_EQ(s["devices"]["sim depth camera"], "running") << s.dump();
  EXPECT_THAT(testing::slurp(dir / "cmnd.log"), ::testing::HasSubstr("perception: fused"));
  client.close();
  EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
}

// perception.mode rgb on the simulator: the colour camera's four views through a network (the
// test's crop model: cmn ships no weights) are what the filter measures; a model that does not
// fit the contract is refused at start, exit 2, naming the file and the shape expected.
TEST(CmndIntegration, RgbPerceptionRunsTheNetworkOnTheSimulatorsColourViews) {
  testing::TempDir dir("cmnd-rgb");
  (void)testing::make_onnx_model("crop", dir.path());
  (void)testing::make_onnx_model("wrong_input", dir.path());
  const std::string cfg = with_sim_keys(sim_config(dir.path(), kTimeScale, 7), "    color_camera: true\n");
  write(dir / "bad.yaml", cfg + "perception:\n  mode: rgb\n  rgb_model: wrong_input.onnx\n");
  const testing::RunResult bad = testing::run_command(kCmnd.string() + " --config " + (dir / "bad.yaml").string(), dir.path());
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_THAT(bad.err, ::testing::HasSubstr("perception.rgb_model"));
  EXPECT_THAT(bad.err, ::testing::HasSubstr("wrong_input.onnx"));
  EXPECT_THAT(bad.err, ::testing::HasSubstr("1x3x224x896"));

  write(dir / "sim.yaml", cfg + "perception:\n  mode: rgb\n  rgb_model: crop.onnx\n");
  NotifyLog notify((dir / "notify").string());
  Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
  ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");
  testing::LineClient client(dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}})["ok"].get<bool>());
  const nlohmann::json s = poll_for_a_panorama(client);
  EXPECT_EQ(s["perception"]["mode"], "rgb") << s.dump();
  EXPECT_EQ(s["perception"]["using"], "rgb") << s.dump();
  EXPECT_EQ(s["perception"]["views"], 4) << s.dump() << "\n" << testing::slurp(dir / "cmnd.log");
  EXPECT_GE(s["perception"]["occupied_share"].get<double>(), 0.0) << s.dump();
  EXPECT_EQ(s["devices"]["sim colour camera"], "running") << s.dump();
  EXPECT_THAT(testing::slurp(dir / "cmnd.log"), ::testing::HasSubstr("perception: rgb"));
  client.close();
  EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
}

TEST(CmndIntegration, PauseStopResumeAndRelocalizeTakeEffect) {
  testing::TempDir dir("cmnd-ctl");
  write(dir / "sim.yaml", sim_config(dir.path(), kTimeScale, 11));
  NotifyLog notify((dir / "notify").string());
  Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
  ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");
  testing::LineClient client(dir / "cmnd.sock");
  ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 25}, {"col", 5}})["ok"].get<bool>());
  const auto iteration = [](const nlohmann::json& s) { return s["iteration"].get<int>(); };
  const auto mode = [](const nlohmann::json& s) { return s["mode"].get<std::string>(); };
  ASSERT_GE(iteration(poll_until(client, [&](const nlohmann::json& s) { return iteration(s) >= 5; })), 5);

  ASSERT_TRUE(client.call({{"cmd", "pause"}})["ok"].get<bool>());
  nlohmann::json s = poll_until(client, [&](const nlohmann::json& j) { return mode(j) == "paused"; });
  ASSERT_EQ(mode(s), "paused") << s.dump();
  const int held = iteration(s);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  s = client.call({{"cmd", "status"}})["status"];
  EXPECT_EQ(iteration(s), held) << "no iteration while paused";

  ASSERT_TRUE(client.call({{"cmd", "resume"}})["ok"].get<bool>());
  s = poll_until(client, [&](const nlohmann::json& j) { return iteration(j) > held + 2; });
  EXPECT_GT(iteration(s), held + 2) << "iterations go on after resume";

  ASSERT_TRUE(client.call({{"cmd", "stop"}})["ok"].get<bool>());
  s = poll_until(client, [&](const nlohmann::json& j) { return mode(j) == "stopped"; });
  ASSERT_EQ(mode(s), "stopped") << s.dump();
  const auto x_m = [&] { return client.call({{"cmd", "metrics"}})["metrics"]["sim_truth"]["x_m"].get<double>(); };
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double x0 = x_m();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // 10 simulated seconds
  EXPECT_NEAR(x_m(), x0, 1e-6) << "the robot stands still after stop";

  ASSERT_TRUE(client.call({{"cmd", "resume"}})["ok"].get<bool>());
  s = poll_until(client, [&](const nlohmann::json& j) { return mode(j) != "stopped"; });
  EXPECT_NE(mode(s), "stopped") << "resume clears the latched stop";
  EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
}

// SIGTERM while a forward or a pivot runs (real time, so each lasts a second or more): the
// daemon halts the control loop first and cancels the worker, and exits 0 at once instead of
// waiting out the motion (a forward's budget is up to ~13 s, past systemd's TimeoutStopSec=5s).
// The zero twist within one period is ControlThread.StopSignalZeroesTheTwistWithinOnePeriod's;
// here the bound is a generous guard, not a latency measurement.
TEST(CmndIntegration, SigtermMidMotionExitsAtOnce) {
  for (const std::string motion : {"forward", "pivot"}) {
    testing::TempDir dir("cmnd-term");
    write(dir / "sim.yaml", sim_config(dir.path(), 1.0, 7));
    NotifyLog notify((dir / "notify").string());
    Daemon cmnd(dir / "sim.yaml", (dir / "notify").string(), dir / "cmnd.log");
    ASSERT_TRUE(notify.wait_for("READY=1")) << testing::slurp(dir / "cmnd.log");
    testing::LineClient client(dir / "cmnd.sock");
    ASSERT_TRUE(client.call({{"cmd", "goal"}, {"row", 10}, {"col", 20}})["ok"].get<bool>());
    const nlohmann::json s = poll_until(client, [&](const nlohmann::json& j) {
      return j["controller"]["active"].get<std::string>() == motion && j["controller"]["remaining"].get<double>() > 0.1;
    });
    ASSERT_EQ(s["controller"]["active"].get<std::string>(), motion) << s.dump();
    client.close();
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(cmnd.terminate(), 0) << testing::slurp(dir / "cmnd.log");
    const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(took_s, 1.0) << motion << ": the daemon waited for the motion to finish";
    std::printf("SIGTERM mid-%s: exited in %.3f s\n", motion.c_str(), took_s);
  }
}

TEST(CmndIntegration, BadConfigIsOneLineAndExitTwo) {
  testing::TempDir dir("cmnd-bad");
  std::string text = sim_config(dir.path(), 1.0, 1);
  write(dir / "typo.yaml", text + "control:\n  rate_hz: 5000\n");
  testing::RunResult r = testing::run_command(kCmnd.string() + " --config " + (dir / "typo.yaml").string(), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("control.rate_hz"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  // Depth perception with no camera: refused at load, naming the key to set.
  write(dir / "blind.yaml", text + "perception:\n  mode: fused\n");
  r = testing::run_command(kCmnd.string() + " --config " + (dir / "blind.yaml").string(), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("perception.mode: is fused, but there is no depth camera: set hal.sim.depth_camera true"),
            std::string::npos) << r.err;

  r = testing::run_command(kCmnd.string() + " --config " + (dir / "missing.yaml").string(), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("missing.yaml"), std::string::npos) << r.err;

  // A real robot whose Kobuki is not plugged in: a start-up error naming the port, not a hang.
  write(dir / "robot.yaml", "hal:\n  kind: devices\n  usb_hotplug: false\n  kobuki:\n    port: /dev/cmn-no-kobuki\n"
                            "map:\n  coarse: " + (kMaps / "aws_small_house_0.4m.cmap").string() + "\n");
  r = testing::run_command(kCmnd.string() + " --config " + (dir / "robot.yaml").string(), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("/dev/cmn-no-kobuki: no such device"), std::string::npos) << r.err;

  r = testing::run_command(kCmnd.string() + " --help", dir.path());
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--config"), std::string::npos);
}

}  // namespace
}  // namespace cmn
