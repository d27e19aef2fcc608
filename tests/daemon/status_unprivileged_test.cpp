// cmnd and cmnctl as an unprivileged user, as a new user runs the demo: configs/demo.yaml (an
// empty status.group) must let the daemon start without root (no chown to a group it is not in)
// and let its own user drive the robot. cmnd runs as uid nobody (forked and dropped here, so it
// can be signalled), cmnctl through `runuser -u nobody`. Needs root to switch users.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "tests/support/line_client.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kBin = fs::path(CMN_BIN_DIR);
const fs::path kDemoConfig = fs::path(CMN_SOURCE_DIR) / "configs" / "demo.yaml";

std::string runuser_path() {
  for (const char* p : {"/usr/sbin/runuser", "/sbin/runuser", "/usr/bin/runuser"})
    if (::access(p, X_OK) == 0) return p;
  return "";
}

// cmnd as `pw`'s user in the background, stderr to `log`; killed if the test ends early.
class DaemonAs {
 public:
  DaemonAs(const passwd& pw, const fs::path& socket, const fs::path& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      if (::setgroups(0, nullptr) != 0 || ::setgid(pw.pw_gid) != 0 || ::setuid(pw.pw_uid) != 0) ::_exit(126);
      const std::string cmnd = (kBin / "cmnd").string();
      ::execl(cmnd.c_str(), "cmnd", "--config", kDemoConfig.c_str(), "--socket", socket.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~DaemonAs() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool alive() const { return pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0; }
  // SIGTERM, then the exit status (-1 if it did not exit within the guard).
  int terminate() { return testing::terminate_child(pid_); }

 private:
  pid_t pid_ = -1;
};

TEST(StatusUnprivileged, TheDemoConfigServesAndObeysItsOwnUnprivilegedUser) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run cmnd and cmnctl as user nobody";
  const std::string runuser = runuser_path();
  if (runuser.empty()) GTEST_SKIP() << "runuser (util-linux) is missing";
  const passwd* found = ::getpwnam("nobody");
  if (found == nullptr) GTEST_SKIP() << "no user nobody";
  const passwd nobody = *found;
  cmn::testing::TempDir logs("cmn_unpriv_logs");
  const std::string as_nobody = runuser + " -u nobody -- ";
  if (cmn::testing::run_command(as_nobody + "test -x " + (kBin / "cmnd").string() + " -a -r " + kDemoConfig.string(),
                                logs.path())
          .code != 0)
    GTEST_SKIP() << "user nobody cannot reach " << kBin << " or " << kDemoConfig << " (a private checkout)";

  cmn::testing::TempDir run_dir("cmn_unpriv_run");  // cmnd's own folder for the socket, as /run/cmnd is
  ASSERT_EQ(::chown(run_dir.path().c_str(), nobody.pw_uid, nobody.pw_gid), 0);
  ASSERT_EQ(::chmod(run_dir.path().c_str(), 0755), 0);
  const fs::path sock = run_dir / "cmnd.sock";
  DaemonAs daemon(nobody, sock, logs / "cmnd.log");
  bool up = false;
  for (int i = 0; i < 400 && !up && daemon.alive(); ++i) {
    up = cmn::testing::LineClient(sock).connected();
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(up) << "cmnd as nobody did not open its socket; its log:\n" << cmn::testing::slurp(logs / "cmnd.log");

  struct stat st{};
  ASSERT_EQ(::lstat(sock.c_str(), &st), 0);
  EXPECT_EQ(st.st_uid, nobody.pw_uid);
  EXPECT_EQ(st.st_gid, nobody.pw_gid) << "an empty group leaves the socket in the daemon's own group";
  EXPECT_EQ(st.st_mode & 07777, 0660u);

  const std::string ctl = as_nobody + (kBin / "cmnctl").string() + " --socket " + sock.string() + " ";
  const auto status = cmn::testing::run_command(ctl + "status --line", logs.path());
  EXPECT_EQ(status.code, 0) << status.err;
  EXPECT_THAT(status.out, HasSubstr("iteration"));
  const auto goal = cmn::testing::run_command(ctl + "goal 10 20", logs.path());
  EXPECT_EQ(goal.code, 0) << goal.err;
  EXPECT_EQ(goal.out, "goal set to (10, 20)\n");
  const auto stop = cmn::testing::run_command(ctl + "stop", logs.path());
  EXPECT_EQ(stop.code, 0) << "the owner may stop the robot: " << stop.err;

  EXPECT_EQ(daemon.terminate(), 0) << cmn::testing::slurp(logs / "cmnd.log");
}

}  // namespace
}  // namespace cmn
