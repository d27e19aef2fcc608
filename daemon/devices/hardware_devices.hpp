#pragma once
// hal.kind devices: the real drivers behind cmnd (docs/hardware.md) — a Kobuki or an ODrive base
// over CAN, an RPLIDAR, optionally a RealSense depth camera — with USB hot-plug watching.

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "daemon/config/daemon_config.hpp"
#include "daemon/devices/robot_devices.hpp"
#include "hal/realsense/v4l2_ops.hpp"

namespace cmn::daemon {

// Where the RealSense driver finds its camera and how it reaches it. cmnd uses the defaults (the
// kernel); tests point them at the emulated D435 (hal/emulators/v4l2_uvc_emulator.hpp) and a
// fake sysfs tree, so the daemon's own wiring of the camera runs against its bytes.
struct CameraSeams {
  std::optional<hal::realsense::V4l2Ops> v4l2;  // empty: the kernel's open/ioctl/mmap/poll
  std::string sysfs_root = "/sys";
  std::string dev_dir = "/dev";
  std::function<bool(std::string& why)> usb_reset;  // empty: libusb's reset of the attached camera
};

// Builds the drivers the config names (nothing is opened yet: open_and_start() does that).
// on_reader_thread_start runs first on every driver's reader thread (the daemon applies the
// thread table's reader row). Throws std::invalid_argument for parameters a driver refuses.
std::unique_ptr<RobotDevices> make_hardware_devices(const DaemonConfig& cfg,
                                                    std::function<void()> on_reader_thread_start,
                                                    const CameraSeams& camera = {});

}  // namespace cmn::daemon
