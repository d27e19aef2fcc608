// The Debian packages that tools/make-deb builds (cmn, cmn-tools, cmn-rgb). Skipped when
// build/cmn_VERSION_*.deb is absent: packing needs the whole release build (CPack's preinstall
// builds every target), so the packages are made explicitly (tools/test-packages, which CI runs,
// installs them in a clean root) rather than by every test run.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "daemon/config/load_config.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

// build/NAME_VERSION_ARCH.deb of this tree's version (an upgrade test leaves another beside it).
fs::path find_deb(const std::string& name) {
  const fs::path build = fs::path(CMN_SOURCE_DIR) / "build";
  const std::string prefix = name + "_" + CMN_PROJECT_VERSION + "_";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(build, ec))
    if (e.path().filename().string().starts_with(prefix) && e.path().extension() == ".deb") return e.path();
  return {};
}

class SystemdPackage : public ::testing::Test {
 protected:
  void SetUp() override {
    deb_ = find_deb("cmn");
    tools_ = find_deb("cmn-tools");
    rgb_ = find_deb("cmn-rgb");
    if (deb_.empty() || tools_.empty() || rgb_.empty()) GTEST_SKIP() << "no build/cmn*_" CMN_PROJECT_VERSION "_*.deb: run tools/make-deb";
  }
  testing::RunResult dpkg_deb(const std::string& args, const fs::path& deb) {
    return testing::run_command("dpkg-deb " + args + " " + deb.string(), dir_.path());
  }
  testing::RunResult dpkg_deb(const std::string& args) { return dpkg_deb(args, deb_); }
  fs::path deb_, tools_, rgb_;
  testing::TempDir dir_{"cmn_deb"};
};

TEST_F(SystemdPackage, ControlFileAndMaintainerScripts) {
  const auto info = dpkg_deb("-I");
  ASSERT_EQ(info.code, 0) << info.err;
  for (const char* line : {"\n Package: cmn\n", "\n Depends: libc6 ", "\n Maintainer: ", "does not enable or start it"})
    EXPECT_NE(info.out.find(line), std::string::npos) << line << "\n" << info.out;
  // The daemon's package carries nothing graphical and no OpenCV (issue 14); the others depend on
  // the same version of it.
  for (const char* lib : {"opencv", "gtk", "qt", "gdal"}) EXPECT_EQ(info.out.find(lib), std::string::npos) << lib;
  for (const fs::path& other : {tools_, rgb_}) {
    const auto i = dpkg_deb("-f", other);
    EXPECT_NE(i.out.find(std::string("Depends: cmn (= ") + CMN_PROJECT_VERSION + ")"), std::string::npos)
        << other << "\n" << i.out;
  }
  EXPECT_NE(dpkg_deb("-f", tools_).out.find("libopencv-highgui406"), std::string::npos);
  EXPECT_NE(dpkg_deb("-f", rgb_).out.find("libopencv-dnn406"), std::string::npos);
  const auto control = testing::run_command("dpkg-deb -e " + deb_.string() + " " + (dir_ / "DEBIAN").string(), dir_.path());
  ASSERT_EQ(control.code, 0) << control.err;
  EXPECT_EQ(testing::slurp(dir_ / "DEBIAN" / "conffiles"), "/etc/cmn/cmnd.yaml\n");
  const std::string postinst = testing::slurp(dir_ / "DEBIAN" / "postinst");
  EXPECT_NE(postinst.find("systemd-sysusers /usr/lib/sysusers.d/cmn.conf"), std::string::npos);
  EXPECT_EQ(postinst.find("systemctl enable"), std::string::npos);
  EXPECT_EQ(postinst.find("systemctl start"), std::string::npos);
  const std::string prerm = testing::slurp(dir_ / "DEBIAN" / "prerm");
  EXPECT_NE(prerm.find("deb-systemd-helper disable cmnd.service cmnd.socket"), std::string::npos) << prerm;
  const std::string postrm = testing::slurp(dir_ / "DEBIAN" / "postrm");
  EXPECT_NE(postrm.find("rm -rf /etc/cmn /var/lib/cmn"), std::string::npos) << postrm;
}

TEST_F(SystemdPackage, ContentsAndAnInstalledConfigThatLoads) {
  const auto contents = dpkg_deb("-c");
  ASSERT_EQ(contents.code, 0) << contents.err;
  for (const char* path : {"./usr/bin/cmnd", "./usr/bin/cmnctl", "./usr/bin/cmn-hw", "./usr/lib/systemd/system/cmnd.service",
                           "./usr/lib/sysusers.d/cmn.conf", "./usr/lib/udev/rules.d/60-cmn.rules",
                           "./etc/cmn/cmnd.yaml", "./usr/share/cmn/maps/aws_small_house_0.4m.cmap",
                           "./usr/share/doc/cmn/copyright", "./usr/share/doc/cmn/changelog.gz"})
    EXPECT_NE(contents.out.find(std::string(path) + "\n"), std::string::npos) << path;
  EXPECT_EQ(contents.out.find("cmn_tests"), std::string::npos);
  EXPECT_EQ(contents.out.find("cmn-map"), std::string::npos) << "cmn-map is cmn-tools'";
  const std::string tools = dpkg_deb("-c", tools_).out;
  for (const char* path : {"./usr/bin/cmn-map", "./usr/bin/cmn-sim", "./usr/share/doc/cmn-tools/copyright"})
    EXPECT_NE(tools.find(std::string(path) + "\n"), std::string::npos) << path << "\n" << tools;
  EXPECT_NE(dpkg_deb("-c", rgb_).out.find("/cmn/cmn-rgb-dnn.so\n"), std::string::npos);

  // The packaged config names the packaged maps: unpack, move its /usr paths into the unpacked
  // tree, and load it.
  const fs::path root = dir_ / "root";
  ASSERT_EQ(testing::run_command("dpkg-deb -x " + deb_.string() + " " + root.string(), dir_.path()).code, 0);
  std::string yaml = testing::slurp(root / "etc" / "cmn" / "cmnd.yaml");
  const std::string installed = ": /usr/share/cmn/maps/";
  int moved = 0;
  for (std::size_t at; (at = yaml.find(installed)) != std::string::npos; ++moved)
    yaml.replace(at, installed.size(), ": " + (root / "usr/share/cmn/maps").string() + "/");
  EXPECT_EQ(moved, 3) << "world, registration and coarse map";
  const DaemonConfig c = parse_config(yaml, root / "etc" / "cmn" / "cmnd.yaml");
  EXPECT_EQ(c.hal.kind, HalKind::kSim);
}

}  // namespace
}  // namespace cmn
