#pragma once
// The device interfaces the daemon is written against (cold-path seam: one virtual call per
// sample, none inside the control law). Drivers, the simulator and the mock implement them.
//
// Lifecycle, called from one owner thread (the daemon's main thread), in this order:
//   open()   claim the device (port, socket, USB handle); throws HalError naming the device and
//            the reason. State kClosed -> kOpen.
//   start()  begin streaming (reader threads, motor enable); throws HalError. -> kRunning.
//   stop()   stop streaming; a base is sent a zero twist first. Never throws; legal in any state.
//   close()  release the device. Never throws; legal in any state.
// state() may be called from any thread at any time.
//
// Staleness: every sample is stamped (hal/types.hpp). A consumer compares the stamp with its own
// clock and treats an old sample as no sample (the control loop forbids forward motion on a stale
// scan, rt/obstacle_stop.hpp). A device whose reader sees nothing for its timeout reports kStale;
// a protocol or I/O error reports kFailed.
//
// Latest-value reads (Base::rt_read, Lidar::rt_latest_scan) never write a partial value into
// `out`: they copy a complete sample or leave `out` exactly as it was and return false, so a
// caller may keep the previous sample and let its stamp say how old it is. Implementations hand
// samples between threads through hal/latest_slot.hpp, which guarantees this.

#include <cstdint>
#include <stdexcept>
#include <string>

#include "hal/types.hpp"

namespace cmn::hal {

class HalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Device {
 public:
  virtual ~Device() = default;
  virtual void open() = 0;
  virtual void start() = 0;
  virtual void stop() noexcept = 0;
  virtual void close() noexcept = 0;
  virtual DeviceState state() const noexcept = 0;
  virtual std::string name() const = 0;  // for messages, e.g. "kobuki /dev/ttyUSB0"
  // Any thread, cold (may lock and allocate): why state() is not kRunning, in words ("no valid
  // packet for 300 ms", "axis 1: MOTOR_FAILED"); "" when it is running or the device cannot say.
  virtual std::string fault() const { return {}; }
};

// A differential-drive base.
//
// Deadman: a twist stands until the next one, but never longer than twist_timeout_s() after it
// was sent; then the base stops (applies zero) until the next twist. This holds whatever happens
// to the sender: a watchdog abort, a crash or a SIGKILL of the control thread or of the process.
// A base implements it with its firmware's command timeout where it has one (set to this value
// at start()), else with a driver-side deadman (hal/deadman.hpp) on the thread that writes to the
// device, so a dead control thread cannot keep the wheels turning. A driver that needs a
// keep-alive resends the standing twist only while it is younger than the timeout. The timeout is
// a parameter of the base (twist_timeout_s, default 0.1 s = 10 periods at 100 Hz, within
// [0.02, 0.5] s: hal/deadman.hpp); whoever configures it must keep it at least two control
// periods, or a single late period stops the robot. The deadman does not latch: the next twist
// drives again.
class Base : public Device {
 public:
  // Control thread: never blocks, allocates or throws. Legal only while running; ignored
  // otherwise. The twist stands as the deadman above allows.
  virtual void rt_send_twist(const Twist& t) noexcept = 0;
  // Control thread: copies the latest odometry and safety flags. False before the first sample,
  // or when no complete copy could be made right now; `out` is then untouched.
  virtual bool rt_read(BaseState& out) noexcept = 0;
  // Any thread: the deadman's timeout in seconds (fixed once the base is constructed).
  virtual double twist_timeout_s() const noexcept = 0;
  // Any thread: how many times the deadman stopped the base (a non-zero twist outlived the
  // timeout) since construction; for status and logs.
  virtual std::uint64_t deadman_trips() const noexcept = 0;
};

// A 2D LiDAR.
class Lidar : public Device {
 public:
  // Any thread (the control loop and the worker both read it): copies the latest complete scan.
  // False before the first one, or when no complete copy could be made right now (a write kept
  // overlapping): `out` is then exactly as it was, never a mix of two scans. Never blocks,
  // allocates or throws.
  virtual bool rt_latest_scan(ScanSample& out) noexcept = 0;
};

// A depth camera (worker thread only: a frame is large and copying it allocates).
class DepthCamera : public Device {
 public:
  // Worker thread: copies the newest complete frame into `out`; false before the first one or
  // while not streaming (`out` is then as it was). The frame's stamp says how old it is.
  virtual bool latest_depth(DepthFrameSample& out) = 0;
  // Any thread: the frames' size, intrinsics, mount and units.
  virtual DepthGeometry geometry() const = 0;
};

// A colour camera (worker or status thread only).
class ColorCamera : public Device {
 public:
  virtual bool latest_image(ColorImage& out) = 0;
};

}  // namespace cmn::hal
