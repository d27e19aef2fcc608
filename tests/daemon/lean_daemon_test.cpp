// The daemon's package links nothing graphical and no OpenCV (issue 14: OpenCV alone brings 40
// packages and 215 MB onto a clean Debian 12 root, docs/packaging.md): what ldd resolves for the
// binaries of package cmn, as built (under tools/test-arm64, by the arm64 loader).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "tests/support/emulation.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

// What lists a program's libraries: ldd; under an emulator, the target's own loader in the root
// the emulator reads libraries from (this machine's ldd takes an arm64 program for a static one).
std::string list_libraries_command() {
  const char* root = std::getenv("QEMU_LD_PREFIX");
  if (testing::emulator_name().empty() || root == nullptr) return "ldd";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(root) / "usr/lib", ec))
    if (entry.path().filename().string().starts_with("ld-linux")) return entry.path().string() + " --list";
  ADD_FAILURE() << "no ld-linux* loader in " << root << "/usr/lib";
  return "ldd";
}

TEST(LeanDaemon, CmndCmnctlAndCmnHwLinkNoOpencvNorAnythingGraphical) {
  testing::TempDir dir("cmn_ldd");
  const std::string ldd_command = list_libraries_command();
  for (const char* binary : {"cmnd", "cmnctl", "cmn-hw"}) {
    const fs::path path = fs::path(CMN_BIN_DIR) / binary;
    const testing::RunResult ldd = testing::run_command(ldd_command + " " + path.string(), dir.path());
    ASSERT_EQ(ldd.code, 0) << binary << ": " << ldd.err;
    EXPECT_NE(ldd.out.find("libc.so.6"), std::string::npos) << "ldd lists the libraries: " << ldd.out;
    for (const char* lib : {"opencv", "libgtk", "libQt", "libgdal", "libX11", "libGL", "libtbb"})
      EXPECT_EQ(ldd.out.find(lib), std::string::npos) << binary << " links " << lib << ":\n" << ldd.out;
  }
}

}  // namespace
}  // namespace cmn
