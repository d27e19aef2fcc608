#pragma once
// umockdev for the USB tests: a testbed built from the device descriptions in
// tests/hal/data/usb/ (umockdev-record format), and a way to run one test under umockdev's
// preload library, which redirects /sys and /dev and emulates udev's netlink events and the
// usbdevfs nodes for libusb.
//
// Discovery reads files only, so its tests use the testbed's folders directly (no preload).
// Monitor and reset tests go through libusb, which looks at /sys and /dev/bus/usb itself: those
// tests call rerun_under_umockdev(), which runs the same test again in a child process started
// by umockdev-wrapper (the child's LD_PRELOAD names libumockdev-preload) and reports its result.

#include <gtest/gtest.h>
#include <umockdev.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <vector>
#include <filesystem>
#include <string>

#include "tests/support/emulation.hpp"
#include "tests/support/run_binary.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn::testing {

inline const std::string kUsbPci = "/sys/devices/pci0000:00/0000:00:14.0";

class UsbTestbed {
 public:
  UsbTestbed() : testbed_(umockdev_testbed_new()) {}
  ~UsbTestbed() { g_object_unref(testbed_); }
  UsbTestbed(const UsbTestbed&) = delete;
  UsbTestbed& operator=(const UsbTestbed&) = delete;

  // Adds the devices of tests/hal/data/usb/<name> (e.g. "kobuki.umockdev").
  void add(const std::string& name) {
    const std::string file = std::string(CMN_SOURCE_DIR) + "/tests/hal/data/usb/" + name;
    GError* error = nullptr;
    if (!umockdev_testbed_add_from_file(testbed_, file.c_str(), &error)) {
      const std::string why = error != nullptr ? error->message : "unknown error";
      if (error != nullptr) g_error_free(error);
      throw std::runtime_error("umockdev: cannot add " + file + ": " + why);
    }
  }
  // Hot-plug, as the kernel announces it: "add" after the device is in sysfs, "remove" before
  // it leaves. `sys_path` is e.g. kUsbPci + "/usb1/1-2".
  void plug(const std::string& name, const std::string& sys_path) {
    add(name);
    umockdev_testbed_uevent(testbed_, sys_path.c_str(), "add");
  }
  void announce(const std::string& sys_path, const char* action) {
    umockdev_testbed_uevent(testbed_, sys_path.c_str(), action);
  }
  void unplug(const std::string& sys_path) {
    const std::vector<std::string> nodes = dev_nodes_below(root() / sys_path.substr(1));
    umockdev_testbed_uevent(testbed_, sys_path.c_str(), "remove");
    umockdev_testbed_remove_device(testbed_, sys_path.c_str());
    remove_leftovers(nodes);
  }

  UMockdevTestbed* handle() const { return testbed_; }
  std::filesystem::path root() const { return umockdev_testbed_get_root_dir(testbed_); }
  std::filesystem::path sys() const { return umockdev_testbed_get_sys_dir(testbed_); }
  std::filesystem::path dev() const { return root() / "dev"; }

  // A symlink as udev's SYMLINK+= makes it: <dev>/<link> -> <target> (relative to the link).
  void dev_symlink(const std::string& link, const std::string& target) const {
    const std::filesystem::path where = dev() / link;
    std::filesystem::create_directories(where.parent_path());
    std::filesystem::create_symlink(target, where);
  }

 private:
  // DEVNAME= of every device at or below `dir` ("bus/usb/001/002", "ttyUSB0").
  static std::vector<std::string> dev_nodes_below(const std::filesystem::path& dir) {
    std::vector<std::string> nodes;
    std::error_code ec;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir, ec)) {
      if (entry.path().filename() != "uevent" || entry.is_symlink(ec)) continue;
      std::ifstream in(entry.path());
      for (std::string line; std::getline(in, line);) {
        if (line.rfind("DEVNAME=", 0) == 0) nodes.push_back(line.substr(8));
      }
    }
    return nodes;
  }
  // umockdev 0.17.16's remove_device leaves the device's bus/<subsystem>/devices and class links,
  // its /dev nodes and their entries in dev/.node behind (re-adding the device then aborts on an
  // existing link); the kernel and udev remove them.
  void remove_leftovers(const std::vector<std::string>& nodes) const {
    std::error_code ec;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(sys(), ec)) {
      if (entry.is_symlink(ec) && !std::filesystem::exists(entry.path(), ec)) {
        std::filesystem::remove(entry.path(), ec);
      }
    }
    for (std::string node : nodes) {
      if (node.rfind("/dev/", 0) == 0) node = node.substr(5);
      std::filesystem::remove(dev() / node, ec);
      std::string flat = node;
      std::replace(flat.begin(), flat.end(), '/', '_');
      std::filesystem::remove(dev() / ".node" / flat, ec);
    }
  }

  UMockdevTestbed* testbed_;
};

inline bool under_umockdev_preload() {
  const char* preload = std::getenv("LD_PRELOAD");
  return preload != nullptr && std::string(preload).find("umockdev-preload") != std::string::npos;
}

// In the umockdev child: returns true, run the test body. Otherwise runs this very test in a
// child under umockdev-wrapper, checks that it ran and passed (its output is in the failure
// message), and returns false: the caller returns at once. Under qemu-user it skips the test:
// there the preload loads, and redirects plain file access, but the testbed's uevent sender
// finds none of its devices ("uevent_sender_send: No such device") and libusb in the child sees
// no USB device, so these tests would test the emulator.
inline bool rerun_under_umockdev() {
  if (under_umockdev_preload()) return true;
  if (!emulator_name().empty()) {
    [] { GTEST_SKIP() << "under emulation (" << emulator_name() << "): umockdev's uevents and usbdevfs do not reach libusb under qemu-user"; }();
    return false;
  }
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string(info->test_suite_name()) + "." + info->name();
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  TempDir dir("cmn_umockdev");
  // umockdev's preload library comes before an ASan runtime in the child's library list;
  // ASan's link-order check would refuse to start, so it is turned off there.
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string asan_options =
      std::string(asan != nullptr ? asan : "") + (asan != nullptr ? ":" : "") +
      "verify_asan_link_order=0";
  const RunResult r = run_command("ASAN_OPTIONS='" + asan_options + "' umockdev-wrapper '" + self +
                                      "' --gtest_filter='" + name + "'",
                                  dir.path());
  EXPECT_EQ(r.code, 0) << "under umockdev-wrapper:\n" << r.out << r.err;
  EXPECT_NE(r.out.find("[  PASSED  ] 1 test"), std::string::npos)
      << "the child did not run " << name << ":\n" << r.out << r.err;
  return false;
}

}  // namespace cmn::testing
