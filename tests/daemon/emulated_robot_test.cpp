// cmnd on the real drivers, end to end, against the byte-level device emulators: `cmn-hw emulate`
// puts a Kobuki and an RPLIDAR on ptys (or an ODrive pair on a CAN socket and an RPLIDAR) with the
// simulator's world behind them, in real time; cmnd drives to a goal through their bytes. The
// LoCoBot run also pulls the RPLIDAR out mid-run and plugs it back: the robot must hold still
// while the LiDAR is gone and finish the drive once it is back, without a restart.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "tests/support/line_client.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

const fs::path kBin = fs::path(CMN_BIN_DIR);
const fs::path kMaps = fs::path(CMN_SOURCE_DIR) / "configs" / "maps";

// The goal is a few cells from a start on open floor, so a real-time run stays short.
constexpr int kGoalRow = 11;
constexpr int kGoalCol = 21;

std::string robot_config(const fs::path& dir, const std::string& base) {
  std::ostringstream y;
  y << "hal:\n  kind: devices\n  base: " << base << "\n  usb_hotplug: false\n"
    << "  kobuki:\n    port: " << (dir / "kobuki").string() << "\n"
    << "  odrive_can:\n    interface: unix:" << (dir / "odrive.sock").string() << "\n"
    << "    wheel_radius_m: 0.0825\n    track_width_m: 0.35\n    watchdog_set_over_usb: true\n"
    << "  rplidar:\n    port: " << (dir / "rplidar").string() << "\n    mount_yaw_deg: 180\n"
    << "  emulator:\n    world: " << (kMaps / "aws_small_house.yaml").string() << "\n"
    << "    registration: " << (kMaps / "aws_small_house_0.4m.reg.yaml").string() << "\n"
    << "    seed: 7\n    start: [-0.3, 1.5, 0.6]\n    rplidar_model: a2m8\n"
    << "map:\n  coarse: " << (kMaps / "aws_small_house_0.4m.cmap").string() << "\n  cell_size_hint_m: 0.4\n  scale: known\n"
    << "status:\n  socket: " << (dir / "cmnd.sock").string() << "\n  group: \"\"\n";
  return y.str();
}

// A child process with its stdin and stdout on pipes and stderr in a file; killed if the test
// ends early.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const fs::path& log) {
    int in[2], out[2];
    if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(in[0], 0);
      ::dup2(out[1], 1);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    stdin_ = in[1];
    stdout_ = out[0];
    ::fcntl(stdout_, F_SETFL, O_NONBLOCK);
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdin_ >= 0) ::close(stdin_);
    if (stdout_ >= 0) ::close(stdout_);
  }
  void send(const std::string& line) {
    const std::string l = line + "\n";
    (void)!::write(stdin_, l.data(), l.size());
  }
  // The next line on its stdout within `limit`.
  std::optional<std::string> read_line(std::chrono::milliseconds limit = 5000ms) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      const std::size_t nl = pending_.find('\n');
      if (nl != std::string::npos) {
        std::string line = pending_.substr(0, nl);
        pending_.erase(0, nl + 1);
        return line;
      }
      char buf[512];
      const ssize_t n = ::read(stdout_, buf, sizeof buf);
      if (n > 0) pending_.append(buf, static_cast<std::size_t>(n));
      else std::this_thread::sleep_for(10ms);
    }
    return std::nullopt;
  }
  // Exit status once it has exited within `limit` (-1: still running).
  int wait_exit(std::chrono::seconds limit) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(50ms);
    }
    return -1;
  }
  bool alive() const { return pid_ > 0 && ::kill(pid_, 0) == 0; }
  int terminate() { return testing::terminate_child(pid_); }

 private:
  pid_t pid_ = -1;
  int stdin_ = -1, stdout_ = -1;
  std::string pending_;
};

bool wait_for_path(const fs::path& p, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    std::error_code ec;
    if (fs::exists(fs::symlink_status(p, ec))) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

// The emulator's true pose, and the cell it is in.
nlohmann::json true_pose(Child& emulator) {
  emulator.send("pose");
  const std::optional<std::string> line = emulator.read_line();
  if (!line) return {};
  return nlohmann::json::parse(*line, nullptr, false);
}

nlohmann::json status_of(testing::LineClient& client) {
  const nlohmann::json r = client.call({{"cmd", "status"}});
  return r.value("ok", false) ? r["status"] : r;
}

struct EmulatedRun {
  testing::TempDir dir{"cmn-emulated"};
  std::unique_ptr<Child> emulator;
  std::unique_ptr<Child> cmnd;

  explicit EmulatedRun(const std::string& base) {
    std::ofstream(dir / "robot.yaml") << robot_config(dir.path(), base);
    emulator = std::make_unique<Child>(
        std::vector<std::string>{(kBin / "cmn-hw").string(), "emulate", "--config", (dir / "robot.yaml").string()},
        dir / "emulator.log");
  }
  bool devices_up(const std::string& base) {
    return wait_for_path(dir / (base == "kobuki" ? "kobuki" : "odrive.sock"), 20s) && wait_for_path(dir / "rplidar", 20s);
  }
  void start_cmnd() {
    cmnd = std::make_unique<Child>(std::vector<std::string>{(kBin / "cmnd").string(), "--config",
                                                            (dir / "robot.yaml").string(), "--goal",
                                                            std::to_string(kGoalRow), std::to_string(kGoalCol),
                                                            "--exit-when-arrived"},
                                   dir / "cmnd.log");
  }
  std::string logs() {
    return "--- cmnd\n" + testing::slurp(dir / "cmnd.log") + "--- emulator\n" + testing::slurp(dir / "emulator.log");
  }
};

void expect_near_goal(const nlohmann::json& pose, const std::string& logs) {
  ASSERT_TRUE(pose.contains("cell")) << pose.dump() << logs;
  EXPECT_LE(std::abs(pose["cell"][0].get<int>() - kGoalRow), 1) << pose.dump() << logs;
  EXPECT_LE(std::abs(pose["cell"][1].get<int>() - kGoalCol), 1) << pose.dump() << logs;
}

TEST(EmulatedRobot, LocobotDrivesToAGoalThroughKobukiAndRplidarBytesAndRidesOutALidarUnplug) {
  EmulatedRun run("kobuki");
  ASSERT_TRUE(run.devices_up("kobuki")) << run.logs();
  const nlohmann::json start = true_pose(*run.emulator);
  ASSERT_TRUE(start.contains("cell")) << start.dump() << run.logs();
  run.start_cmnd();
  ASSERT_TRUE(wait_for_path(run.dir / "cmnd.sock", 30s)) << run.logs();
  testing::LineClient client(run.dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());

  // Once the robot is under way, the LiDAR is pulled out: within a moment cmnd says which device
  // is gone, and the robot does not move while it is.
  nlohmann::json s = nlohmann::json::object();
  for (int i = 0; i < 600; ++i) {
    s = status_of(client);
    if (s.value("iteration", 0) >= 3) break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_GE(s.value("iteration", 0), 3) << s.dump() << run.logs();
  run.emulator->send("unplug lidar");
  for (int i = 0; i < 50 && s.dump().find("waiting for devices") == std::string::npos; ++i) {
    std::this_thread::sleep_for(100ms);
    s = status_of(client);
  }
  ASSERT_NE(s.dump().find("waiting for devices: rplidar"), std::string::npos) << s.dump() << run.logs();
  std::this_thread::sleep_for(500ms);  // the robot brakes at its ramp and stands
  const nlohmann::json held_from = true_pose(*run.emulator);
  std::this_thread::sleep_for(1500ms);
  const nlohmann::json held_to = true_pose(*run.emulator);
  EXPECT_NEAR(held_from["x_m"].get<double>(), held_to["x_m"].get<double>(), 0.005) << "moved without a LiDAR";
  EXPECT_NEAR(held_from["y_m"].get<double>(), held_to["y_m"].get<double>(), 0.005) << "moved without a LiDAR";

  run.emulator->send("replug lidar");
  const int code = run.cmnd->wait_exit(400s);
  ASSERT_EQ(code, 0) << run.logs();
  expect_near_goal(true_pose(*run.emulator), run.logs());
  const std::string log = testing::slurp(run.dir / "cmnd.log");
  EXPECT_NE(log.find("robot held: rplidar"), std::string::npos) << log;
  EXPECT_NE(log.find("every device runs again"), std::string::npos) << log;
  EXPECT_EQ(run.emulator->terminate(), 0) << run.logs();
}

// The CAN base, with an axis error mid-run: the base fails with the error's name, the robot holds,
// and a privileged `resume` sends Clear_Errors and the drive goes on to the goal.
TEST(EmulatedRobot, OdriveBaseDrivesToAGoalThroughCanFramesAndResumesAfterAnAxisError) {
  EmulatedRun run("odrive_can");
  ASSERT_TRUE(run.devices_up("odrive_can")) << run.logs();
  run.start_cmnd();
  ASSERT_TRUE(wait_for_path(run.dir / "cmnd.sock", 30s)) << run.logs();
  testing::LineClient client(run.dir / "cmnd.sock");
  ASSERT_TRUE(client.connected());
  nlohmann::json s = nlohmann::json::object();
  for (int i = 0; i < 600 && s.value("iteration", 0) < 3; ++i) {
    std::this_thread::sleep_for(100ms);
    s = status_of(client);
  }
  ASSERT_GE(s.value("iteration", 0), 3) << s.dump() << run.logs();
  run.emulator->send("axis_error left 0x40");
  for (int i = 0; i < 50 && s.dump().find("MOTOR_FAILED") == std::string::npos; ++i) {
    std::this_thread::sleep_for(100ms);
    s = status_of(client);
  }
  ASSERT_NE(s.dump().find("MOTOR_FAILED"), std::string::npos) << s.dump() << run.logs();
  std::this_thread::sleep_for(2s);  // failed is latched: it does not clear by itself
  s = status_of(client);
  EXPECT_NE(s.dump().find("failed"), std::string::npos) << s.dump();
  const nlohmann::json resumed = client.call({{"cmd", "resume"}});
  ASSERT_TRUE(resumed.value("ok", false)) << resumed.dump();
  const int code = run.cmnd->wait_exit(400s);
  ASSERT_EQ(code, 0) << run.logs();
  expect_near_goal(true_pose(*run.emulator), run.logs());
  EXPECT_EQ(run.emulator->terminate(), 0) << run.logs();
}

TEST(EmulatedRobot, EmulateRefusesAConfigWithoutAWorld) {
  testing::TempDir dir("cmn-emulate-bad");
  std::ofstream(dir / "sim.yaml") << "hal:\n  kind: devices\nmap:\n  coarse: " << (kMaps / "aws_small_house_0.4m.cmap").string()
                                  << "\n";
  const testing::RunResult r = testing::run_command((kBin / "cmn-hw").string() + " emulate --config " + (dir / "sim.yaml").string(), dir.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("hal.emulator.world: is required"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace cmn
