// The RealSense depth and colour cameras end to end against the emulated D435: node found by USB
// identity in a fake sysfs tree, frames -> clouds in the robot frame, the stall -> one USB reset
// -> recovery / failure policy, unplug and replug.
#include <gtest/gtest.h>

#include <linux/videodev2.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "hal/emulators/v4l2_uvc_emulator.hpp"
#include "hal/io/device_link.hpp"
#include "hal/realsense/node_finder.hpp"
#include "hal/realsense/realsense_camera.hpp"
#include "tests/support/fake_sysfs.hpp"

namespace cmn::hal::realsense {
namespace {

namespace fs = std::filesystem;
using emulators::DepthScene;
using emulators::UvcCameraEmulator;

bool wait_for(const std::function<bool()>& cond, double seconds = 10.0) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return cond();
}

using testing::FakeSysfs;

constexpr const char* kSerial = "123456789012";

class RealsenseCamera : public ::testing::Test {
 protected:
  RealsenseCamera() : emu(scene()) {
    emu.add_node(emulators::d435_depth_node("/dev/video0"));
    emu.add_node(emulators::d435_color_node("/dev/video2"));
    sysfs.add_usb_node("2-1", "8086", "0b07", kSerial, 0, "video0");
    sysfs.add_usb_node("2-1", "8086", "0b07", kSerial, 3, "video2");
    sysfs.add_platform_node("video9");
  }
  static DepthScene scene() {
    DepthScene s;
    s.wall_z_m = 3.0;
    s.box = true;  // a box face 1.5 m ahead, 0.4 m square, centred on the optical axis
    s.box_x0_m = -0.2;
    s.box_x1_m = 0.2;
    s.box_y0_m = -0.2;
    s.box_y1_m = 0.2;
    s.box_z_m = 1.5;
    s.holes = {{0, 0, 100, 480}};  // the left 100 columns: no data (the D4xx's left band)
    return s;
  }
  RealsenseParams params() {
    RealsenseParams p;
    p.serial = kSerial;
    const auto in = emulators::emulated_intrinsics(scene(), 848, 480);
    p.intrinsics = {in.fx_px, in.fy_px, in.ppx_px, in.ppy_px};
    p.mount = {0.0, 0.0, 0.3, 0.0, 0.0, 0.0};
    p.decimation = 4;
    p.min_depth_m = 0.2f;
    p.max_depth_m = 6.0f;
    p.silence_timeout_s = 0.5;  // 15 frame periods: a loaded machine does not fake a stall
    p.reset_recovery_s = 2.0;
    p.usb_reset = [this](std::string& why) {
      ++reset_calls;
      return emu.usb_reset(why);
    };
    p.sysfs_root = sysfs.root().string();
    p.dev_dir = "/dev";
    p.ops = emu.ops();
    return p;
  }
  UvcCameraEmulator emu;
  FakeSysfs sysfs;
  std::atomic<int> reset_calls{0};
};

TEST_F(RealsenseCamera, StreamsCloudsOfTheSceneInTheRobotFrame) {
  RealsenseDepth cam(params());
  cam.open();
  EXPECT_EQ(cam.state(), DeviceState::kOpen);
  const TimeNs t0 = monotonic_now_ns();
  cam.start();
  PointCloudSample cloud;
  ASSERT_TRUE(wait_for([&] { return cam.latest_cloud(cloud); }));
  EXPECT_GE(cloud.stamp_ns, t0);
  EXPECT_LE(cloud.stamp_ns, monotonic_now_ns());
  // 212 x 120 decimated pixels, minus the 25 columns of the hole.
  EXPECT_EQ(cloud.points_m.size(), static_cast<std::size_t>((212 - 25) * 120));
  std::size_t box = 0;
  for (const auto& p : cloud.points_m) {
    const bool on_wall = std::abs(p[0] - 3.0f) < 0.002f;
    const bool on_box = std::abs(p[0] - 1.5f) < 0.002f;
    ASSERT_TRUE(on_wall || on_box) << p[0];
    if (on_box) {
      ++box;
      EXPECT_LE(std::abs(p[1]), 0.201f);          // robot y = -optical x
      EXPECT_LE(std::abs(p[2] - 0.3f), 0.201f);   // robot z = mount - optical y
    }
    // The hole: nothing from the image's left band, which is the robot's left (y > 0) at the wall.
    EXPECT_LT(p[1] / p[0], (423.5 - 100.0 + 4) / params().intrinsics.fx_px);
  }
  // The box spans 0.4 m at 1.5 m: 0.4 / 1.5 * fx pixels each way, every 4th.
  const double side_px = 0.4 / 1.5 * params().intrinsics.fx_px;
  EXPECT_NEAR(static_cast<double>(box), (side_px / 4) * (side_px / 4), side_px / 2);
  // The same stream as Z16 frames, with the geometry they were configured with.
  DepthFrameSample frame;
  ASSERT_TRUE(cam.latest_depth(frame));
  EXPECT_GE(frame.stamp_ns, t0);
  EXPECT_EQ(frame.width_px, 848);
  EXPECT_EQ(frame.height_px, 480);
  EXPECT_GE(frame.stride_bytes, 2u * 848u);
  EXPECT_EQ(frame.z16.size(), frame.stride_bytes * 480u);
  const Z16View v = frame.view();
  EXPECT_EQ(v.at(424, 240), 1500);  // the box at the image's centre, 1.5 m in mm
  EXPECT_EQ(v.at(800, 20), 3000);   // the wall
  EXPECT_EQ(v.at(10, 240), 0);      // the hole
  EXPECT_EQ(cam.geometry().width_px, 848);
  EXPECT_DOUBLE_EQ(cam.geometry().intrinsics.fx_px, params().intrinsics.fx_px);
  EXPECT_DOUBLE_EQ(cam.geometry().mount.z_m, 0.3);
  EXPECT_DOUBLE_EQ(cam.geometry().depth_units_m, params().depth_units_m);
  ASSERT_TRUE(wait_for([&] { return cam.status().fps_measured > 0.0; }));
  const auto st = cam.status();
  EXPECT_EQ(st.state, DeviceState::kRunning);
  EXPECT_EQ(st.node, "/dev/video0");
  EXPECT_EQ(st.serial, kSerial);
  EXPECT_EQ(st.format, "Z16 848x480");
  EXPECT_GT(st.fps_measured, 0.0);
  EXPECT_LT(st.fps_measured, 45.0);  // cannot beat the emulated 30 fps by much
  EXPECT_GT(st.frames, 0u);
  EXPECT_EQ(st.resets, 0u);
  cam.close();
  EXPECT_EQ(cam.state(), DeviceState::kClosed);
  EXPECT_EQ(emu.open_files(), 0);
}

TEST_F(RealsenseCamera, StallIsResetOnceAndRecoversThenFailsWhenResetDoesNotHelp) {
  RealsenseDepth cam(params());
  cam.start();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));

  emu.set_stalled(true);  // frames cease; a reset clears it
  ASSERT_TRUE(wait_for([&] { return cam.status().resets == 1; }));
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  const auto frames = cam.status().frames;
  ASSERT_TRUE(wait_for([&] { return cam.status().frames > frames + 3; }));
  EXPECT_EQ(reset_calls.load(), 1);
  EXPECT_EQ(emu.usb_resets(), 1u);
  EXPECT_GE(cam.status().reconnects, 1u);

  emu.set_reset_clears_stall(false);
  emu.set_stalled(true);  // stops again; this time the reset does not help
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kFailed; }));
  const auto st = cam.status();
  EXPECT_EQ(st.resets, 2u);  // one per stall, not one per time-out
  EXPECT_EQ(reset_calls.load(), 2);
  EXPECT_NE(st.fault.find("after a USB reset"), std::string::npos) << st.fault;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(cam.state(), DeviceState::kFailed);  // latched
  EXPECT_EQ(reset_calls.load(), 2);
  cam.close();
  EXPECT_EQ(emu.open_files(), 0);
}

TEST_F(RealsenseCamera, FailedResetIsAFailure) {
  auto p = params();
  p.usb_reset = [this](std::string& why) {
    ++reset_calls;
    why = "LIBUSB_ERROR_ACCESS";
    return false;
  };
  RealsenseDepth cam(p);
  cam.start();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  emu.set_stalled(true);
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kFailed; }));
  EXPECT_EQ(reset_calls.load(), 1);
  EXPECT_NE(cam.status().fault.find("LIBUSB_ERROR_ACCESS"), std::string::npos) << cam.status().fault;
}

TEST_F(RealsenseCamera, UnplugGoesStaleAtOnceAndReplugRecovers) {
  auto p = params();
  p.silence_timeout_s = 5.0;  // the loss must be seen from ENODEV, not from silence
  RealsenseDepth cam(p);
  cam.start();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  emu.unplug();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kStale; }, 2.0));
  const auto st = cam.status();
  EXPECT_NE(st.fault.find("No such device"), std::string::npos) << st.fault;
  EXPECT_EQ(st.resets, 0u);
  EXPECT_EQ(reset_calls.load(), 0);
  emu.replug();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  const auto frames = cam.status().frames;
  ASSERT_TRUE(wait_for([&] { return cam.status().frames > frames; }));
  EXPECT_GE(cam.status().reconnects, 1u);
  EXPECT_EQ(reset_calls.load(), 0);
}

TEST_F(RealsenseCamera, HotplugNoticeDropsTheNodeAndFindsItAgain) {
  auto p = params();
  p.silence_timeout_s = 5.0;
  RealsenseDepth cam(p);
  cam.start();
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  const auto reconnects = cam.status().reconnects;
  cam.request_reconnect("usb: device left");
  ASSERT_TRUE(wait_for([&] { return cam.status().reconnects > reconnects; }));
  ASSERT_TRUE(wait_for([&] { return cam.state() == DeviceState::kRunning; }));
  EXPECT_EQ(reset_calls.load(), 0);
}

TEST_F(RealsenseCamera, ColorStreamConvertsYuyvBars) {
  auto p = params();
  RealsenseColor cam(p);
  cam.start();
  ColorImage img;
  ASSERT_TRUE(wait_for([&] { return cam.latest_image(img); }));
  ASSERT_EQ(img.width_px, 848);
  ASSERT_EQ(img.height_px, 480);
  ASSERT_EQ(img.rgb.size(), 848u * 480u * 3u);
  const auto bars = emulators::emulated_color_bars();
  for (std::size_t i = 0; i < bars.size(); ++i) {
    const std::size_t u = (2 * i + 1) * 848 / (2 * bars.size());  // the bar's centre column
    const std::size_t at = (240 * 848 + u) * 3;
    for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(img.rgb[at + c], bars[i][c], 3) << "bar " << i << " channel " << c;
  }
  EXPECT_EQ(cam.status().node, "/dev/video2");
  EXPECT_EQ(cam.status().format, "YUYV 848x480");
}

TEST_F(RealsenseCamera, WrongSerialIsAClearOpenError) {
  auto p = params();
  p.serial = "999";
  RealsenseDepth cam(p);
  try {
    cam.open();
    FAIL();
  } catch (const HalError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("serial 999"), std::string::npos) << msg;
    EXPECT_NE(msg.find(kSerial), std::string::npos) << msg;  // what it saw instead
  }
  EXPECT_EQ(cam.state(), DeviceState::kClosed);
}

TEST_F(RealsenseCamera, RejectsBadParameters) {
  auto p = params();
  p.width_px = 1280;
  p.height_px = 720;
  EXPECT_THROW(RealsenseDepth{p}, std::invalid_argument);
  p = params();
  p.fps = 60;
  EXPECT_THROW(RealsenseDepth{p}, std::invalid_argument);
  p = params();
  p.decimation = 0;
  EXPECT_THROW(RealsenseDepth{p}, std::invalid_argument);
}

TEST(RealsenseNodeFinder, FindsTheNodeBySerialAmongTwoCameras) {
  FakeSysfs sysfs;
  UvcCameraEmulator emu;
  // Camera A (D435) on 2-1 and camera B (D455) on 2-2; B's numbers are lower, as may happen after
  // a re-plug, so a /dev/videoN guess would pick the wrong one.
  emu.add_node(emulators::d435_depth_node("/dev/video4"));
  emu.add_node(emulators::d435_color_node("/dev/video6"));
  emu.add_node(emulators::d435_depth_node("/dev/video0"));
  emu.add_node(emulators::d435_color_node("/dev/video2"));
  sysfs.add_usb_node("2-1", "8086", "0b07", "111111111111", 0, "video4");
  sysfs.add_usb_node("2-1", "8086", "0b07", "111111111111", 3, "video6");
  sysfs.add_usb_node("2-2", "8086", "0b5c", "222222222222", 0, "video0");
  sysfs.add_usb_node("2-2", "8086", "0b5c", "222222222222", 3, "video2");
  sysfs.add_usb_node("1-4", "046d", "0825", "ABCDEF", 0, "video8");  // a webcam
  sysfs.add_platform_node("video9");
  const auto ops = emu.ops();

  const auto all = list_usb_video_nodes(sysfs.root().string(), "/dev");
  ASSERT_EQ(all.size(), 5u);  // the platform node has no USB identity

  NodeQuery q;
  q.pixelformat = V4L2_PIX_FMT_Z16;
  q.serial = "111111111111";
  auto m = find_video_node(ops, sysfs.root().string(), "/dev", q);
  ASSERT_TRUE(m.found) << m.why;
  EXPECT_EQ(m.node.dev_path, "/dev/video4");
  EXPECT_EQ(m.node.pid, 0x0b07);

  q.serial = "222222222222";
  m = find_video_node(ops, sysfs.root().string(), "/dev", q);
  ASSERT_TRUE(m.found) << m.why;
  EXPECT_EQ(m.node.dev_path, "/dev/video0");
  EXPECT_EQ(m.node.pid, 0x0b5c);
  EXPECT_EQ(m.node.interface_number, 0);

  q.pixelformat = V4L2_PIX_FMT_YUYV;  // the colour node of the same camera
  m = find_video_node(ops, sysfs.root().string(), "/dev", q);
  ASSERT_TRUE(m.found) << m.why;
  EXPECT_EQ(m.node.dev_path, "/dev/video2");

  q.serial = "";  // two cameras and no serial: refuse to guess
  q.pixelformat = V4L2_PIX_FMT_Z16;
  m = find_video_node(ops, sysfs.root().string(), "/dev", q);
  EXPECT_FALSE(m.found);
  EXPECT_NE(m.why.find("2 RealSense cameras"), std::string::npos) << m.why;

  q.serial = "222222222222";  // a VID:PID hint that excludes the D455
  q.ids = {{0x8086, 0x0b07}};
  m = find_video_node(ops, sysfs.root().string(), "/dev", q);
  EXPECT_FALSE(m.found);

  // The driver itself picks the right node through the same walk.
  RealsenseParams p;
  p.serial = "222222222222";
  p.intrinsics = {420.0, 420.0, 423.5, 239.5};
  p.sysfs_root = sysfs.root().string();
  p.ops = ops;
  RealsenseDepth cam(p);
  cam.open();
  EXPECT_EQ(cam.status().node, "/dev/video0");
  EXPECT_EQ(cam.status().serial, "222222222222");
  cam.close();
}

}  // namespace
}  // namespace cmn::hal::realsense
