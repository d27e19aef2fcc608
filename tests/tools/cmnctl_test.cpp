// cmnctl as a user runs it, against the real StatusServer with a fake backend on a temporary
// socket: every subcommand's output and exit code (docs/DESIGN.md §6.1), an unreachable daemon,
// bad usage, and --watch until Ctrl-C.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fcntl.h>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "daemon/status/server.hpp"
#include "tests/support/fake_status_backend.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using cmn::testing::FakeStatusBackend;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

const fs::path kBin = fs::path(CMN_BIN_DIR) / "cmnctl";

int lines_in(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

class CmnctlCli : public ::testing::Test {
 protected:
  void SetUp() override {
    status::StatusServerParams p;
    p.listen.path = sock_;
    p.listen.accept_activation = false;
    server_ = std::make_unique<status::StatusServer>(p, backend_);
    server_->start();
  }

  cmn::testing::RunResult run(const std::string& args) {
    return cmn::testing::run_command(kBin.string() + " --socket " + sock_.string() + " " + args, tmp_.path());
  }
  // A failure of usage: exit 2, one line on stderr naming `what`, the daemon never asked.
  void expect_usage_error(const cmn::testing::RunResult& r, const std::string& what) {
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(lines_in(r.err), 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr(what));
    EXPECT_THAT(backend_.calls(), IsEmpty());
  }

  cmn::testing::TempDir tmp_{"cmnctl_test"};
  fs::path sock_ = tmp_ / "cmnd.sock";
  FakeStatusBackend backend_;
  std::unique_ptr<status::StatusServer> server_;
};

TEST_F(CmnctlCli, StatusPrintsAlignedLinesForPeople) {
  const auto r = run("status");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("mode        exploring   (iteration 42)\n"));
  EXPECT_THAT(r.out, HasSubstr("estimate    (2, 3) E   confidence 0.81   entropy 0.75 nats\n"));
  EXPECT_THAT(r.out, HasSubstr("goal        (4, 6)   path 6 cells\n"));
  EXPECT_THAT(r.out, HasSubstr("scale       0.410 x 0.375 m per cell (+-6%, +-5%), 3 of 13 scale layers active\n"));
  EXPECT_THAT(r.out, HasSubstr("hypotheses  (2, 3) E 0.81 | (3, 5) N 0.12\n"));
  EXPECT_THAT(r.out, HasSubstr("command     forward: completed\n"));
  EXPECT_THAT(r.out, HasSubstr("controller  pivot -> yaw N, 0.50 rad left\n"));
  EXPECT_THAT(r.out, HasSubstr("obstacle    clear, nearest 0.75 m ahead (stops within 0.25 m), scan 0.12 s old\n"));
  EXPECT_THAT(r.out, HasSubstr("perception  lidar\n"));
  EXPECT_THAT(r.out, HasSubstr("devices     base ok, lidar stale\n"));
  EXPECT_THAT(r.out, HasSubstr("faults      none\n"));
  EXPECT_THAT(r.out, HasSubstr("loop        100 Hz, 1234 iterations, 2 overruns, 1 skipped, wake-up p50 12 p99 40 max 85 us\n"));
  EXPECT_EQ(lines_in(r.out), 12);
  EXPECT_EQ(r.err, "");
}

TEST_F(CmnctlCli, StatusShowsTheContinuousPoseWithItsSpread) {
  status::StatusSnapshot snap = cmn::testing::sample_snapshot();
  snap.pose = status::StatusSnapshot::ContinuousPose{12.345, 5.672, 1.5708, 0.04, 0.0, 0.01, 0.05, 1234, 0.02};
  backend_.set_snapshot(snap);
  const auto r = run("status");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("pose        x 12.35 y 5.67 cells, yaw 90.0 deg, std 0.20 cells 2.9 deg, 1234 particles, "
                               "rival 0.02\n"));
  EXPECT_EQ(lines_in(r.out), 13);
  const auto j = run("status --json");
  ASSERT_EQ(j.code, 0) << j.err;
  const auto parsed = nlohmann::json::parse(j.out);
  EXPECT_EQ(parsed["pose"]["particles"], 1234) << j.out;
}

TEST_F(CmnctlCli, StatusSaysWhatTheRobotMeasuresWithAndWhyNotTheCamera) {
  status::StatusSnapshot snap = cmn::testing::sample_snapshot();
  snap.perception = {"fused", "fused", "", 4};
  backend_.set_snapshot(snap);
  EXPECT_THAT(run("status").out, HasSubstr("perception  fused (4 depth views)\n"));
  snap.perception = {"fused", "lidar", "sim depth camera: no frame since the robot came to rest; measuring with the LiDAR alone", 0};
  backend_.set_snapshot(snap);
  EXPECT_THAT(run("status").out, HasSubstr("perception  lidar (perception fused): sim depth camera: no frame since the robot "
                                           "came to rest; measuring with the LiDAR alone\n"));
  snap.perception = {"rgb", "rgb", "", 4, 0.25};
  backend_.set_snapshot(snap);
  EXPECT_THAT(run("status").out, HasSubstr("perception  rgb (4 colour views, 25% occupied)\n"));
  snap.perception = {"fused", "lidar", "sim depth camera: no frame since the robot came to rest; measuring with the LiDAR alone", 0};
  backend_.set_snapshot(snap);
  const auto parsed = nlohmann::json::parse(run("status --json").out);
  EXPECT_EQ(parsed["perception"]["mode"], "fused");
  EXPECT_EQ(parsed["perception"]["using"], "lidar");
  EXPECT_EQ(parsed["perception"]["views"], 0);
}

TEST_F(CmnctlCli, StatusShowsALatchedFaultAndNoGoal) {
  status::StatusSnapshot s = cmn::testing::sample_snapshot();
  s.mode = status::Mode::kStopped;
  s.goal.reset();
  s.faults = {true, {"lidar stale 0.6 s", "e-stop"}};
  backend_.set_snapshot(s);
  const auto r = run("status");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("mode        stopped"));
  EXPECT_THAT(r.out, HasSubstr("goal        none\n"));
  EXPECT_THAT(r.out, HasSubstr("faults      LATCHED: lidar stale 0.6 s; e-stop\n"));
}

TEST_F(CmnctlCli, StatusJsonIsTheStatusObject) {
  const auto r = run("status --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(lines_in(r.out), 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["mode"], "exploring");
  EXPECT_EQ(j["estimate"]["heading"], "E");
  EXPECT_EQ(j["loop"]["overruns"], 2);
}

TEST_F(CmnctlCli, MotionCommandsReachTheDaemon) {
  const std::pair<const char*, const char*> cases[] = {{"goal 3 2", "goal set to (3, 2)\n"},
                                                       {"pause", "paused\n"},
                                                       {"resume", "resumed\n"},
                                                       {"stop", "stopped (latched until resume)\n"},
                                                       {"relocalize", "relocalizing from a uniform belief\n"}};
  for (const auto& [args, out] : cases) {
    const auto r = run(args);
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    EXPECT_EQ(r.out, out);
  }
  EXPECT_THAT(backend_.commands(), ElementsAre("goal 3 2", "pause", "resume", "stop", "relocalize"));
}

TEST_F(CmnctlCli, ARefusedGoalExitsOneWithTheDaemonsReason) {
  const auto r = run("goal 40 3");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "cmnctl: " + sock_.string() + ": goal (40, 3) is outside the map\n");
  EXPECT_EQ(r.out, "");
}

TEST_F(CmnctlCli, MetricsPrintsTheDaemonsJson) {
  const auto r = run("metrics");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out), nlohmann::json({{"iterations", 42}, {"queue_rejections", 0}}));
}

// What tools/run-demo prints per iteration: the demo needs nothing but cmnctl to show progress.
TEST_F(CmnctlCli, StatusLineIsOneLineOfProgress) {
  const auto r = run("status --line");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "exploring  iteration   42  estimate (2, 3) E  confidence 0.81  scale 0.41x0.38 m  last forward\n");
  status::StatusSnapshot s = cmn::testing::sample_snapshot();
  s.mode = status::Mode::kArrived;
  s.iteration = 12345;
  s.last_command = {};
  s.scale.estimated = false;  // a known scale is not repeated on every line
  backend_.set_snapshot(s);
  EXPECT_EQ(run("status --line").out, "arrived    iteration 12345  estimate (2, 3) E  confidence 0.81  last -\n");
  // A stop says why, and whether it lasts: tools/run-demo waits out a stop that is not latched.
  s.mode = status::Mode::kStopped;
  s.faults = {false, {"a device is stale or failed"}};
  backend_.set_snapshot(s);
  EXPECT_EQ(run("status --line").out,
            "stopped    iteration 12345  estimate (2, 3) E  confidence 0.81  last -  fault a device is stale or failed\n");
  s.faults = {true, {"e-stop (resume clears it)"}};
  backend_.set_snapshot(s);
  EXPECT_EQ(run("status --line").out,
            "stopped    iteration 12345  estimate (2, 3) E  confidence 0.81  last -  fault LATCHED: e-stop (resume clears it)\n");
}

TEST_F(CmnctlCli, MetricsTruthCellPrintsWhereTheSimulatedRobotReallyIs) {
  backend_.set_metrics({{"iterations", 42},
                        {"sim_truth", {{"x_m", 1.5}, {"y_m", 2.0}, {"yaw_rad", 0.25}, {"cell", {7, 12}}}}});
  const auto r = run("metrics --truth-cell");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "(7, 12)\n");
}

TEST_F(CmnctlCli, MetricsTruthCellWithoutASimulatorSaysUnknown) {
  const auto r = run("metrics --truth-cell");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "unknown\n");
  backend_.set_metrics({{"sim_truth", {{"cell", "somewhere"}}}});
  EXPECT_EQ(run("metrics --truth-cell").out, "unknown\n");
}

TEST_F(CmnctlCli, SnapshotWritesAPngWhereTheUserAsks) {
  const fs::path out = tmp_ / "belief.png";
  const auto r = run("snapshot " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("wrote " + out.string()));
  const cv::Mat img = cv::imread(out.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.cols, 256);
}

TEST_F(CmnctlCli, SnapshotNeedsAPngName) {
  expect_usage_error(run("snapshot " + (tmp_ / "belief.jpg").string()), "belief.jpg");
  EXPECT_FALSE(fs::exists(tmp_ / "belief.jpg"));
}

TEST_F(CmnctlCli, SnapshotIntoAMissingFolderIsBadInput) {
  const auto r = run("snapshot " + (tmp_ / "nowhere" / "b.png").string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("nowhere"));
}

TEST_F(CmnctlCli, AnUnreachableDaemonExitsOneNamingTheSocket) {
  const fs::path missing = tmp_ / "none.sock";
  const auto r = cmn::testing::run_command(kBin.string() + " --socket " + missing.string() + " status", tmp_.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "cmnctl: cannot connect to " + missing.string() +
                       ": No such file or directory (is cmnd running?)\n");
}

TEST_F(CmnctlCli, TheSocketComesFromTheEnvironmentWithoutTheOption) {
  const auto r = cmn::testing::run_command("CMN_SOCKET=" + sock_.string() + " " + kBin.string() + " pause", tmp_.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(backend_.commands(), ElementsAre("pause"));
  const auto d = cmn::testing::run_command("env -u CMN_SOCKET " + kBin.string() + " pause", tmp_.path());
  if (!fs::exists("/run/cmnd/cmnd.sock")) {
    EXPECT_EQ(d.code, 1);
    EXPECT_THAT(d.err, HasSubstr("/run/cmnd/cmnd.sock"));
  }
}

TEST_F(CmnctlCli, BadUsageExitsTwoWithOneLine) {
  expect_usage_error(run(""), "subcommand is required");
  expect_usage_error(run("fly"), "unknown command 'fly'");
  expect_usage_error(run("goal x 3"), "ROW");
  expect_usage_error(run("goal 3"), "COL");
  expect_usage_error(run("goal 1 2 3"), "3");
  expect_usage_error(run("status --bogus"), "--bogus");
  expect_usage_error(run("status --interval-s 2"), "--watch");
  expect_usage_error(run("status --watch --interval-s 0"), "interval");
  expect_usage_error(run("snapshot"), "OUT");
  expect_usage_error(run("status --line --json"), "--line");
  expect_usage_error(run("status --line --watch"), "--line");
}

TEST_F(CmnctlCli, HelpEverywhere) {
  for (const char* sub : {"", "status", "goal", "pause", "resume", "stop", "relocalize", "metrics", "snapshot"}) {
    const auto r = run(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub << ": " << r.err;
    EXPECT_THAT(r.out, HasSubstr("Usage:")) << sub;
  }
  EXPECT_THAT(backend_.calls(), IsEmpty());
}

// Starts cmnctl with stdout into a file, waits until it has drawn `frames` frames, then sends
// SIGINT. Returns the exit status and the output.
std::pair<int, std::string> watch_until(const fs::path& bin, const std::vector<std::string>& args, const fs::path& out,
                                        const std::string& frame_marker, int frames) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    std::vector<char*> argv{const_cast<char*>(bin.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  std::string text;
  const auto drawn = [&] {
    text = cmn::testing::slurp(out);
    std::size_t n = 0;
    for (std::size_t at = text.find(frame_marker); at != std::string::npos; at = text.find(frame_marker, at + 1)) ++n;
    return n >= static_cast<std::size_t>(frames);
  };
  for (int i = 0; i < 4000 && !drawn(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), cmn::testing::slurp(out)};
}

TEST_F(CmnctlCli, WatchRedrawsUntilCtrlC) {
  const auto [code, out] = watch_until(kBin, {"--socket", sock_.string(), "status", "--watch", "--interval-s", "0.02"},
                                       tmp_ / "watch.txt", "mode        exploring", 3);
  EXPECT_EQ(code, 0);
  std::size_t frames = 0;
  for (std::size_t at = out.find("\nloop        100 Hz"); at != std::string::npos; at = out.find("\nloop        100 Hz", at + 1))
    ++frames;
  EXPECT_GE(frames, 3u) << out;
}

TEST_F(CmnctlCli, WatchJsonPrintsOneLinePerFrame) {
  const auto [code, out] = watch_until(kBin, {"--socket", sock_.string(), "status", "--watch", "--json", "--interval-s", "0.02"},
                                       tmp_ / "watch.jsonl", "\n", 3);
  EXPECT_EQ(code, 0);
  std::istringstream lines(out);
  int parsed = 0;
  for (std::string line; std::getline(lines, line);)
    if (nlohmann::json::parse(line, nullptr, false).value("mode", "") == "exploring") ++parsed;
  EXPECT_GE(parsed, 3);
}

}  // namespace
}  // namespace cmn
