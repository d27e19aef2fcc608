// The pieces every serial / CAN driver shares: SerialPort on a pty (the emulators' transport),
// PtyEndpoint's unplug / replug, DeviceLink's states and reconnects, and EmulatedWorld's wheels.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "hal/devices.hpp"
#include "hal/emulators/emulated_world.hpp"
#include "hal/emulators/pty_endpoint.hpp"
#include "hal/io/device_link.hpp"
#include "hal/serial/serial_port.hpp"
#include "tests/support/emulation.hpp"
#include "tests/support/walled_room.hpp"

namespace cmn::hal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("cmn-serial-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

template <class F>
bool eventually(F&& condition, std::chrono::milliseconds limit = 5000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return condition();
}

std::string read_all_for(SerialPort& port, std::chrono::milliseconds limit) {
  std::string got;
  std::array<std::uint8_t, 256> buf{};
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    const long n = port.read_some(buf);
    if (n > 0) got.append(reinterpret_cast<const char*>(buf.data()), static_cast<std::size_t>(n));
    std::this_thread::sleep_for(1ms);
  }
  return got;
}

TEST(SerialPort, CarriesBytesBothWaysOverAPtyThroughItsSymlink) {
  emu::PtyEndpoint pty(temp_dir() / "dev-a");
  SerialPort port = SerialPort::open(pty.device_path(), 115200);
  const std::string hello = "\xAA\x55\x03hello";
  ASSERT_TRUE(pty.write_all({reinterpret_cast<const std::uint8_t*>(hello.data()), hello.size()}));
  EXPECT_EQ(read_all_for(port, 100ms), hello);
  const std::array<std::uint8_t, 3> cmd{0xA5, 0x25, 0x00};
  ASSERT_TRUE(port.write_all(cmd, 100));
  std::array<std::uint8_t, 8> buf{};
  ASSERT_TRUE(eventually([&] { return pty.wait_readable(10); }));
  EXPECT_EQ(pty.read_some(buf), 3);
  EXPECT_EQ(buf[0], 0xA5);
  EXPECT_EQ(buf[1], 0x25);
  EXPECT_EQ(buf[2], 0x00);  // raw: no line discipline turned the 0 into anything
}

TEST(SerialPort, OpensAt256000AndAt1000000Baud) {
  // Rates without a Bnnn constant go through TCSETS2, which qemu-user 7.2 (Debian 12) does not
  // translate: ENOSYS there, while an arm64 kernel has it.
  CMN_SKIP_UNDER_EMULATION("qemu-user does not translate the TCSETS2 ioctl (custom baud rates)");
  emu::PtyEndpoint pty;
  EXPECT_NO_THROW(SerialPort::open(pty.device_path(), 256000));
  EXPECT_NO_THROW(SerialPort::open(pty.device_path(), 1000000));
}

TEST(SerialPort, RefusesAnUnsupportedBaudRateByName) {
  emu::PtyEndpoint pty;
  try {
    SerialPort::open(pty.device_path(), 12345);
    FAIL() << "opened at 12345 baud";
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("baud rate 12345 is not supported"));
  }
}

TEST(SerialPort, AMissingPortSaysSoAndPointsAtCmnHwList) {
  try {
    SerialPort::open("/dev/cmn-no-such-port", 115200);
    FAIL();
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/dev/cmn-no-such-port: no such device"));
    EXPECT_THAT(e.what(), HasSubstr("cmn-hw list"));
  }
}

TEST(SerialPort, ASecondOpenOfTheSamePortIsBusyEvenForRoot) {
  emu::PtyEndpoint pty;
  SerialPort first = SerialPort::open(pty.device_path(), 115200);
  try {
    SerialPort::open(pty.device_path(), 115200);
    FAIL() << "opened a port another driver holds";
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("busy"));
  }
  first.close();
  EXPECT_NO_THROW(SerialPort::open(pty.device_path(), 115200));  // free again once closed
}

TEST(SerialPort, AFileThatIsNotATtyIsNotASerialPort) {
  const fs::path f = temp_dir() / "not-a-tty";
  { std::FILE* fp = std::fopen(f.c_str(), "w"); std::fclose(fp); }
  try {
    SerialPort::open(f.string(), 115200);
    FAIL();
  } catch (const HalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not a serial port"));
  }
}

TEST(SerialPort, DtrOnAPtyIsReportedUnsupportedNotFatal) {
  emu::PtyEndpoint pty;
  SerialPort port = SerialPort::open(pty.device_path(), 115200);
  errno = 0;
  EXPECT_FALSE(port.set_dtr(true));
  EXPECT_EQ(errno, ENOTTY);
}

TEST(PtyEndpoint, UnplugFailsTheDriversReadsAndRemovesTheLinkReplugRestoresIt) {
  const fs::path link = temp_dir() / "dev-b";
  emu::PtyEndpoint pty(link);
  SerialPort port = SerialPort::open(link.string(), 115200);
  std::array<std::uint8_t, 16> buf{};
  EXPECT_EQ(port.read_some(buf), 0);  // idle is not an error
  pty.unplug();
  EXPECT_EQ(port.read_some(buf), -1);  // gone
  EXPECT_FALSE(fs::exists(fs::symlink_status(link)));
  pty.replug();
  EXPECT_TRUE(fs::is_symlink(link));
  SerialPort again = SerialPort::open(link.string(), 115200);
  const std::uint8_t x = 0x42;
  ASSERT_TRUE(pty.write_all({&x, 1}));
  EXPECT_EQ(read_all_for(again, 50ms), "\x42");
}

TEST(PtyEndpoint, RefusesToReplaceAFileThatIsNotASymlink) {
  const fs::path f = temp_dir() / "regular";
  { std::FILE* fp = std::fopen(f.c_str(), "w"); std::fclose(fp); }
  EXPECT_THROW(emu::PtyEndpoint{f}, std::runtime_error);
  EXPECT_TRUE(fs::is_regular_file(f));
}

// A session over one end of a socketpair: a "packet" is any byte; 'X' means "the device reports
// an error"; EOF means the device is gone.
class PairSession : public LinkSession {
 public:
  std::atomic<int> connect_calls{0};
  std::atomic<bool> refuse{false};
  std::atomic<int> peer_fd{-1};

  int connect() override {
    ++connect_calls;
    if (refuse.load()) throw HalError("pair: no such device");
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, sv) != 0) throw HalError("socketpair");
    fd_ = sv[0];
    peer_fd.store(sv[1]);
    last_.store(0);
    return fd_;
  }
  bool on_readable(TimeNs now_ns, std::string& why) override {
    char b[64];
    const ssize_t n = ::read(fd_, b, sizeof b);
    if (n == 0) {
      why = "pair: EOF";
      return false;
    }
    if (n > 0) {
      if (b[0] == 'X' && link != nullptr) link->fail("pair: the device reports error 7");
      last_.store(now_ns);
    }
    return true;
  }
  bool on_tick(TimeNs, std::string&) override { return true; }
  void disconnect() noexcept override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  TimeNs last_valid_ns() const noexcept override { return last_.load(); }
  void send_from_device(char c) { (void)!::write(peer_fd.load(), &c, 1); }
  void unplug_device() { ::close(peer_fd.exchange(-1)); }

  DeviceLink* link = nullptr;

 private:
  int fd_ = -1;
  std::atomic<TimeNs> last_{0};
};

LinkTiming quick_timing() {
  LinkTiming t;
  t.silence_timeout_s = 0.2;
  t.reconnect_min_s = 0.02;
  t.reconnect_max_s = 0.1;
  return t;
}

TEST(DeviceLink, RunningWhileDataFlowsStaleWhenSilentAndSaysForHowLong) {
  PairSession s;
  DeviceLink link("pair", s, quick_timing());
  s.link = &link;
  link.connect_now();
  EXPECT_EQ(link.state(), DeviceState::kOpen);
  link.start();
  EXPECT_EQ(link.state(), DeviceState::kStale);  // no packet yet: not running
  s.send_from_device('a');
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kRunning; }));
  EXPECT_EQ(link.fault(), "");
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kStale; }));
  EXPECT_THAT(link.fault(), HasSubstr("no valid packet for"));
  link.stop();
  EXPECT_EQ(link.state(), DeviceState::kClosed);
}

TEST(DeviceLink, ALostDeviceIsStaleAtOnceAndReconnectsWithoutARestart) {
  PairSession s;
  DeviceLink link("pair", s, quick_timing());
  link.start();
  s.send_from_device('a');
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kRunning; }));
  s.refuse = true;  // unplugged: the node is gone until replugged
  s.unplug_device();
  ASSERT_TRUE(eventually([&] { return !link.connected(); }, 150ms)) << "noticed only by the silence time-out";
  EXPECT_EQ(link.state(), DeviceState::kStale);
  EXPECT_THAT(link.fault(), HasSubstr("pair: EOF"));
  EXPECT_EQ(link.losses(), 1U);
  ASSERT_TRUE(eventually([&] { return s.connect_calls.load() >= 3; }));  // retries with back-off
  s.refuse = false;
  ASSERT_TRUE(eventually([&] { return link.connected(); }));
  s.send_from_device('b');
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kRunning; }));
  EXPECT_GE(link.connects(), 2U);
}

TEST(DeviceLink, AReportedErrorLatchesFailedUntilCleared) {
  PairSession s;
  DeviceLink link("pair", s, quick_timing());
  s.link = &link;
  link.start();
  s.send_from_device('X');
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kFailed; }));
  EXPECT_THAT(link.fault(), HasSubstr("error 7"));
  s.send_from_device('a');  // data still flows: still failed
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(link.state(), DeviceState::kFailed);
  link.clear_fault();
  s.send_from_device('a');
  EXPECT_TRUE(eventually([&] { return link.state() == DeviceState::kRunning; }));
}

TEST(DeviceLink, AHotPlugReportDropsTheConnectionAtOnce) {
  PairSession s;
  DeviceLink link("pair", s, quick_timing());
  link.start();
  s.send_from_device('a');
  ASSERT_TRUE(eventually([&] { return link.state() == DeviceState::kRunning; }));
  link.request_reconnect("USB device 0403:6001 left");
  ASSERT_TRUE(eventually([&] { return s.connect_calls.load() >= 2; }));
  EXPECT_EQ(link.losses(), 1U);
}

TEST(DeviceLink, AMissingDeviceAtStartUpIsAnError) {
  PairSession s;
  s.refuse = true;
  DeviceLink link("pair", s, quick_timing());
  EXPECT_THROW(link.connect_now(), HalError);
  EXPECT_EQ(link.state(), DeviceState::kClosed);
}

TEST(DeviceLink, RefusesNonsenseTiming) {
  PairSession s;
  LinkTiming t = quick_timing();
  t.silence_timeout_s = 0.0;
  EXPECT_THROW(DeviceLink("pair", s, t), std::invalid_argument);
  t = quick_timing();
  t.reconnect_max_s = 0.001;
  EXPECT_THROW(DeviceLink("pair", s, t), std::invalid_argument);
}

WorldMap open_room() { return cmn::testing::walled_room(4.0, 3.0); }

emu::EmulatedWorldParams quiet_world() {
  emu::EmulatedWorldParams p;
  p.sim.physics.wheel_lag_s = 0.0;
  p.sim.physics.step_fraction_sigma = 0.0;
  p.sim.physics.step_turn_fraction_sigma = 0.0;
  p.sim.physics.linear_slip_sigma = 0.0;
  p.sim.physics.angular_slip_sigma = 0.0;
  p.sim.physics.yaw_drift_sigma_rad_per_m = 0.0;
  p.sim.lidar.range_noise_sigma_m = 0.0;
  return p;
}

TEST(EmulatedWorld, WheelsDriveTheRobotAndTheEncodersCountTheirTravel) {
  TimeNs now = 1'000'000'000;
  emu::EmulatedWorld world(open_room(), quiet_world(), 1, [&] { return now; });
  world.set_pose(Pose2(1.0, 1.5, 0.0));
  world.command_wheels(0.2, 0.2);
  now += 1'000'000'000;  // 1 s straight
  const emu::WheelReadout r = world.wheels();
  EXPECT_NEAR(r.left_travel_m, 0.2, 1e-6);
  EXPECT_NEAR(r.right_travel_m, 0.2, 1e-6);
  EXPECT_NEAR(world.pose().position_m.x(), 1.2, 1e-6);
  const double b = world.wheel_base_m();
  world.command_wheels(-0.1, 0.1);  // turn in place at 0.2 / b rad/s
  now += 500'000'000;
  const emu::WheelReadout t = world.wheels();
  EXPECT_NEAR(t.yaw_rad, 0.5 * 0.2 / b, 1e-6);
  EXPECT_NEAR(t.right_travel_m - r.right_travel_m, 0.05, 1e-6);
  EXPECT_FALSE(t.bumper);
}

TEST(EmulatedWorld, AWallStallsTheWheelsAndPressesTheBumper) {
  TimeNs now = 0;
  emu::EmulatedWorld world(open_room(), quiet_world(), 1, [&] { return now; });
  world.set_pose(Pose2(3.5, 1.5, 0.0));  // 0.5 m from the east wall, radius 0.18
  world.command_wheels(0.3, 0.3);
  now += 3'000'000'000;
  const emu::WheelReadout r = world.wheels();
  EXPECT_LT(world.pose().position_m.x(), 4.0 - 0.18 + 1e-6);
  EXPECT_LT(r.left_travel_m, 0.4);  // stalled: 0.9 m commanded
  now += 10'000'000;
  EXPECT_TRUE(world.wheels().bumper);
  world.command_wheels(-0.2, -0.2);
  now += 200'000'000;
  EXPECT_FALSE(world.wheels().bumper);
}

TEST(EmulatedWorld, TheScanSeesTheWallWhereTheRobotIs) {
  TimeNs now = 0;
  emu::EmulatedWorld world(open_room(), quiet_world(), 1, [&] { return now; });
  world.set_pose(Pose2(3.0, 1.5, 0.0));
  Scan s;
  world.scan(s);
  ASSERT_FALSE(s.ranges_m.empty());
  EXPECT_NEAR(s.ranges_m[0], 1.0, 0.06);  // the east wall, 1 m ahead
}

}  // namespace
}  // namespace cmn::hal
