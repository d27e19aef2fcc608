// The Debian package that tools/make-deb builds. Skipped when build/cmn_*.deb is absent: packing
// needs the whole release build (CPack's preinstall builds every target), a minute or more on the
// shared CI cores, so the package is made explicitly rather than by every test run.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "daemon/config/load_config.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

fs::path find_deb() {
  const fs::path build = fs::path(CMN_SOURCE_DIR) / "build";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(build, ec))
    if (e.path().filename().string().starts_with("cmn_") && e.path().extension() == ".deb") return e.path();
  return {};
}

class SystemdPackage : public ::testing::Test {
 protected:
  void SetUp() override {
    deb_ = find_deb();
    if (deb_.empty()) GTEST_SKIP() << "no build/cmn_*.deb: run tools/make-deb";
  }
  testing::RunResult dpkg_deb(const std::string& args) {
    return testing::run_command("dpkg-deb " + args + " " + deb_.string(), dir_.path());
  }
  fs::path deb_;
  testing::TempDir dir_{"cmn_deb"};
};

TEST_F(SystemdPackage, ControlFileAndMaintainerScripts) {
  const auto info = dpkg_deb("-I");
  ASSERT_EQ(info.code, 0) << info.err;
  for (const char* line : {"\n Package: cmn\n", "\n Depends: libc6 ", "\n Maintainer: ", "does not enable or start it"})
    EXPECT_NE(info.out.find(line), std::string::npos) << line << "\n" << info.out;
  const auto control = testing::run_command("dpkg-deb -e " + deb_.string() + " " + (dir_ / "DEBIAN").string(), dir_.path());
  ASSERT_EQ(control.code, 0) << control.err;
  EXPECT_EQ(testing::slurp(dir_ / "DEBIAN" / "conffiles"), "/etc/cmn/cmnd.yaml\n");
  const std::string postinst = testing::slurp(dir_ / "DEBIAN" / "postinst");
  EXPECT_NE(postinst.find("systemd-sysusers /usr/lib/sysusers.d/cmn.conf"), std::string::npos);
  EXPECT_EQ(postinst.find("systemctl enable"), std::string::npos);
  EXPECT_EQ(postinst.find("systemctl start"), std::string::npos);
}

TEST_F(SystemdPackage, ContentsAndAnInstalledConfigThatLoads) {
  const auto contents = dpkg_deb("-c");
  ASSERT_EQ(contents.code, 0) << contents.err;
  for (const char* path : {"./usr/bin/cmn-map", "./usr/bin/cmn-sim", "./usr/lib/systemd/system/cmnd.service",
                           "./usr/lib/sysusers.d/cmn.conf", "./usr/lib/udev/rules.d/60-cmn.rules",
                           "./etc/cmn/cmnd.yaml", "./usr/share/cmn/maps/aws_small_house_0.4m.cmap"})
    EXPECT_NE(contents.out.find(std::string(path) + "\n"), std::string::npos) << path;
  EXPECT_EQ(contents.out.find("cmn_tests"), std::string::npos);

  // The packaged config names the packaged maps: unpack, move its /usr paths into the unpacked
  // tree, and load it.
  const fs::path root = dir_ / "root";
  ASSERT_EQ(testing::run_command("dpkg-deb -x " + deb_.string() + " " + root.string(), dir_.path()).code, 0);
  std::string yaml = testing::slurp(root / "etc" / "cmn" / "cmnd.yaml");
  const std::string installed = ": /usr/share/cmn/maps/";
  int moved = 0;
  for (std::size_t at; (at = yaml.find(installed)) != std::string::npos; ++moved)
    yaml.replace(at, installed.size(), ": " + (root / "usr/share/cmn/maps").string() + "/");
  EXPECT_EQ(moved, 2);
  const DaemonConfig c = parse_config(yaml, root / "etc" / "cmn" / "cmnd.yaml");
  EXPECT_EQ(c.hal.kind, HalKind::kSim);
}

}  // namespace
}  // namespace cmn
