// The daemon's package links nothing graphical and no OpenCV (issue 14: OpenCV alone brings 40
// packages and 215 MB onto a clean Debian 12 root, docs/packaging.md): what ldd resolves for the
// binaries of package cmn, as built.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

TEST(LeanDaemon, CmndCmnctlAndCmnHwLinkNoOpencvNorAnythingGraphical) {
  testing::TempDir dir("cmn_ldd");
  for (const char* binary : {"cmnd", "cmnctl", "cmn-hw"}) {
    const fs::path path = fs::path(CMN_BIN_DIR) / binary;
    const testing::RunResult ldd = testing::run_command("ldd " + path.string(), dir.path());
    ASSERT_EQ(ldd.code, 0) << binary << ": " << ldd.err;
    EXPECT_NE(ldd.out.find("libc.so.6"), std::string::npos) << "ldd lists the libraries: " << ldd.out;
    for (const char* lib : {"opencv", "libgtk", "libQt", "libgdal", "libX11", "libGL", "libtbb"})
      EXPECT_EQ(ldd.out.find(lib), std::string::npos) << binary << " links " << lib << ":\n" << ldd.out;
  }
}

}  // namespace
}  // namespace cmn
