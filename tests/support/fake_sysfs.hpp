#pragma once
// A sysfs tree shaped like the kernel's, for the RealSense node finder (hal/realsense/
// node_finder.hpp): class/video4linux/videoN links to the node's directory under its USB
// interface, whose `device` link points at the interface; the interface's parent is the USB device
// with idVendor / idProduct / serial, in a TempDir removed at scope exit.

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/temp_dir.hpp"

namespace cmn::testing {

class FakeSysfs {
 public:
  const std::filesystem::path& root() const { return dir_.path(); }

  // Video node `video` (e.g. "video0") on interface `interface_number` of USB device `usb` ("2-1").
  void add_usb_node(const std::string& usb, const std::string& vid, const std::string& pid, const std::string& serial,
                    int interface_number, const std::string& video) {
    const std::filesystem::path dev = root() / "devices/pci0000:00/0000:00:14.0/usb2" / usb;
    write_file(dev / "idVendor", vid);
    write_file(dev / "idProduct", pid);
    write_file(dev / "serial", serial);
    const std::filesystem::path intf = dev / (usb + ":1." + std::to_string(interface_number));
    write_file(intf / "bInterfaceNumber", (interface_number < 10 ? "0" : "") + std::to_string(interface_number));
    link_node(intf, video);
  }
  // A node that is not on USB (vivid, a platform camera).
  void add_platform_node(const std::string& video) {
    const std::filesystem::path dev = root() / "devices/platform/vivid.0";
    std::filesystem::create_directories(dev);
    link_node(dev, video);
  }

 private:
  static void write_file(const std::filesystem::path& p, const std::string& text) {
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text << "\n";
  }
  void link_node(const std::filesystem::path& device_dir, const std::string& video) {
    const std::filesystem::path node = device_dir / "video4linux" / video;
    std::filesystem::create_directories(node);
    std::filesystem::create_directory_symlink(device_dir, node / "device");
    std::filesystem::create_directories(root() / "class/video4linux");
    std::filesystem::create_directory_symlink(node, root() / "class/video4linux" / video);
  }

  TempDir dir_{"cmn_rs_sysfs"};
};

}  // namespace cmn::testing
