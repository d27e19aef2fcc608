// cmnd's real devices (daemon/devices/hardware_devices.cpp) built from a config, on the Kobuki and
// RPLIDAR emulators over ptys and the emulated D435 behind the V4L2 seam: what status says of each
// device, the fault the worker holds for, and the watchdog rule (an unplugged device holds the
// robot but does not get cmnd killed; a camera that stops leaves the robot on its LiDAR).

#include "daemon/devices/hardware_devices.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "hal/emulators/emulated_world.hpp"
#include "hal/emulators/kobuki_emulator.hpp"
#include "hal/emulators/rplidar_emulator.hpp"
#include "hal/emulators/v4l2_uvc_emulator.hpp"
#include "tests/support/fake_sysfs.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/walled_room.hpp"

namespace cmn::daemon {
namespace {

using namespace std::chrono_literals;

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds limit = 10000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return pred();
}

std::string all_states(const RobotDevices& d) {
  std::string s;
  for (const auto& [name, state] : d.states()) s += name + " = " + state + "\n";
  return s;
}

// A Kobuki and an RPLIDAR emulated on ptys in a 4 x 3 m room, and the config that points cmnd at them.
struct EmulatedBaseAndLidar {
  testing::TempDir dir{"cmn-hw-devices"};
  hal::emu::EmulatedWorld world{testing::walled_room(4.0, 3.0), world_params(), 1};
  hal::emu::KobukiEmulator kobuki{world, kobuki_params(dir)};
  hal::emu::RplidarEmulator rplidar{world, rplidar_params(dir)};
  DaemonConfig cfg;

  EmulatedBaseAndLidar() {
    world.set_pose(Pose2(2.0, 1.5, 0.0));
    rplidar.start();
    cfg.hal.kind = HalKind::kDevices;
    cfg.hal.usb_hotplug = false;
    cfg.hal.kobuki.port = (dir / "kobuki").string();
    cfg.hal.rplidar.port = (dir / "rplidar").string();
  }
  static hal::emu::EmulatedWorldParams world_params() {
    hal::emu::EmulatedWorldParams wp;
    wp.sim.lidar.beams = 400;
    return wp;
  }
  static hal::emu::KobukiEmulatorParams kobuki_params(const testing::TempDir& d) {
    hal::emu::KobukiEmulatorParams kp;
    kp.link_path = d / "kobuki";
    return kp;
  }
  static hal::emu::RplidarEmulatorParams rplidar_params(const testing::TempDir& d) {
    hal::emu::RplidarEmulatorParams rp;
    rp.link_path = d / "rplidar";
    return rp;
  }
};

TEST(HardwareDevices, StatusNamesEachDeviceAnUnplugHoldsTheRobotButKeepsTheWatchdog) {
  EmulatedBaseAndLidar rig;
  hal::emu::KobukiEmulator& kobuki = rig.kobuki;
  hal::emu::RplidarEmulator& rplidar = rig.rplidar;
  DaemonConfig& cfg = rig.cfg;
  const std::unique_ptr<RobotDevices> devices = make_hardware_devices(cfg, {});
  EXPECT_FALSE(devices->watchdog_ok()) << "nothing is started yet";
  devices->open_and_start();
  ASSERT_TRUE(eventually([&] { return devices->fault().empty(); })) << devices->fault();
  EXPECT_TRUE(devices->watchdog_ok());
  ASSERT_TRUE(eventually([&] { return all_states(*devices).find("UDID") != std::string::npos; })) << all_states(*devices);
  const std::string states = all_states(*devices);
  EXPECT_NE(states.find("kobuki " + cfg.hal.kobuki.port + " = running; firmware 1.2.0, hardware 1.0.4"), std::string::npos)
      << states;
  EXPECT_NE(states.find("rplidar " + cfg.hal.rplidar.port + " = running; A2"), std::string::npos) << states;
  EXPECT_NE(states.find("health good"), std::string::npos) << states;

  rplidar.unplug();
  ASSERT_TRUE(eventually([&] { return !devices->fault().empty(); }, 2000ms));
  EXPECT_NE(devices->fault().find("rplidar " + cfg.hal.rplidar.port + ": stale"), std::string::npos) << devices->fault();
  EXPECT_TRUE(devices->watchdog_ok()) << "an unplug must not get cmnd killed: the driver reconnects";
  rplidar.replug();
  EXPECT_TRUE(eventually([&] { return devices->fault().empty(); })) << devices->fault();

  const nlohmann::json m = devices->metrics();
  EXPECT_GE(m["rplidar"]["losses"].get<int>(), 1) << m.dump();
  EXPECT_GT(m["kobuki"]["packets"].get<int>(), 10) << m.dump();
  devices->stop_and_close();
  EXPECT_FALSE(devices->watchdog_ok());
  EXPECT_GT(kobuki.commands().zero_base_controls, 0u) << "the base is left with an explicit zero";
}


// hal.realsense with color: the daemon's wiring of both streams (node search by serial in sysfs,
// the config's intrinsics and mount) delivers Z16 frames and RGB images through RobotDevices, and
// a camera that stalls and cannot be reset is reported without holding the robot or the watchdog.
TEST(HardwareDevices, RealsenseDepthAndColourStreamAndAFailedCameraDoesNotHoldTheRobot) {
  EmulatedBaseAndLidar rig;
  constexpr const char* kSerial = "123456789012";
  hal::emulators::DepthScene scene;
  scene.wall_z_m = 2.0;
  hal::emulators::UvcCameraEmulator camera(scene);
  camera.add_node(hal::emulators::d435_depth_node("/dev/video0"));
  camera.add_node(hal::emulators::d435_color_node("/dev/video2"));
  camera.set_reset_clears_stall(false);
  testing::FakeSysfs sysfs;
  sysfs.add_usb_node("2-1", "8086", "0b07", kSerial, 0, "video0");
  sysfs.add_usb_node("2-1", "8086", "0b07", kSerial, 3, "video2");
  CameraSeams seams;
  seams.v4l2 = camera.ops();
  seams.sysfs_root = sysfs.root().string();
  int resets = 0;
  seams.usb_reset = [&](std::string& why) {
    ++resets;
    return camera.usb_reset(why);
  };

  DaemonConfig& cfg = rig.cfg;
  cfg.hal.realsense.enabled = true;
  cfg.hal.realsense.color = true;
  cfg.hal.realsense.serial = kSerial;
  const auto in = hal::emulators::emulated_intrinsics(scene, 848, 480);
  cfg.hal.realsense.fx = in.fx_px;
  cfg.hal.realsense.fy = in.fy_px;
  cfg.hal.realsense.ppx = in.ppx_px;
  cfg.hal.realsense.ppy = in.ppy_px;
  cfg.hal.realsense.timeout_s = 0.5;
  const std::unique_ptr<RobotDevices> devices = make_hardware_devices(cfg, {}, seams);
  ASSERT_NE(devices->depth(), nullptr);
  ASSERT_NE(devices->color(), nullptr);
  devices->open_and_start();
  ASSERT_TRUE(eventually([&] { return devices->fault().empty(); })) << devices->fault();

  hal::DepthFrameSample frame;
  ASSERT_TRUE(eventually([&] { return devices->depth()->latest_depth(frame); }));
  EXPECT_EQ(frame.width_px, 848);
  EXPECT_EQ(frame.height_px, 480);
  EXPECT_EQ(frame.view().at(424, 240), 2000) << "the emulated wall, 2 m ahead, in mm";
  EXPECT_DOUBLE_EQ(devices->depth()->geometry().intrinsics.fx_px, in.fx_px);
  EXPECT_DOUBLE_EQ(devices->depth()->geometry().mount.z_m, cfg.hal.realsense.mount_z_m);
  hal::ColorImage image;
  ASSERT_TRUE(eventually([&] { return devices->color()->latest_image(image); }));
  ASSERT_EQ(image.width_px, 848);
  ASSERT_EQ(image.height_px, 480);
  const auto bars = hal::emulators::emulated_color_bars();
  const std::size_t first_bar_centre = 848 / (2 * bars.size());
  for (std::size_t c = 0; c < 3; ++c)
    EXPECT_NEAR(image.rgb[(240 * 848 + first_bar_centre) * 3 + c], bars[0][c], 3) << "channel " << c;
  const std::string states = all_states(*devices);
  EXPECT_NE(states.find("realsense depth /dev/video0 = running; Z16 848x480 on /dev/video0"), std::string::npos)
      << states;
  EXPECT_NE(states.find("realsense color /dev/video2 = running; YUYV 848x480 on /dev/video2"), std::string::npos)
      << states;
  ASSERT_TRUE(eventually([&] {
    const nlohmann::json m = devices->metrics();
    return m["realsense"]["frames"].get<int>() > 0 && m["realsense_color"]["frames"].get<int>() > 0;
  })) << devices->metrics().dump();

  // Frames cease and the one USB reset does not bring them back: both streams fail, say why, and
  // the robot is not held for it (the worker goes on with the LiDAR and says so).
  camera.set_stalled(true);
  ASSERT_TRUE(eventually([&] {
    const std::string s = all_states(*devices);
    return s.find("realsense depth /dev/video0 = failed") != std::string::npos &&
           s.find("realsense color /dev/video2 = failed") != std::string::npos;
  })) << all_states(*devices);
  EXPECT_GE(resets, 1);
  EXPECT_TRUE(devices->fault().empty()) << devices->fault();
  EXPECT_TRUE(devices->watchdog_ok());
  // No new frame comes (the worker waits for one stamped after its pivot, then goes on without).
  ASSERT_TRUE(devices->depth()->latest_depth(frame));
  std::this_thread::sleep_for(200ms);
  hal::DepthFrameSample later;
  ASSERT_TRUE(devices->depth()->latest_depth(later));
  EXPECT_EQ(later.stamp_ns, frame.stamp_ns);
  devices->stop_and_close();
  EXPECT_EQ(camera.open_files(), 0);
}

}  // namespace
}  // namespace cmn::daemon
