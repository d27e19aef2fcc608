#pragma once
// The devices cmnd drives, whichever HAL they come from (the simulator, or the real drivers of
// hal.kind devices): the base and the LiDAR the control loop reads, the other devices whose state
// gates motion, and their health for status, metrics and the worker.
//
// Threads: open_and_start() and stop_and_close() from the daemon's main thread; base() and
// lidar() hand out the devices (their own thread rules apply); watched() is fixed after
// construction; states(), fault(), metrics() from any thread (status, worker); clear_faults()
// from the worker thread (on a privileged resume).

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hal/devices.hpp"

namespace cmn::daemon {

class RobotDevices {
 public:
  virtual ~RobotDevices() = default;
  virtual hal::Base& base() = 0;
  virtual hal::Lidar& lidar() = 0;
  // Devices beside the base and the LiDAR whose state gates motion (none today: a depth camera
  // that delivers nothing leaves the robot on its LiDAR, perception.mode's fallback).
  virtual std::vector<const hal::Device*> watched() const { return {}; }
  // The depth camera, or nullptr when there is none. Its lifecycle is the devices'; frames from
  // the worker thread (hal/devices.hpp).
  virtual hal::DepthCamera* depth() { return nullptr; }
  // The colour camera (perception.mode rgb), or nullptr; as depth().
  virtual hal::ColorCamera* color() { return nullptr; }

  // Claims and starts every device. Throws hal::HalError naming the device and the reason (cmnd
  // then exits 2: a missing port at start-up is a configuration problem, not a fault to wait out).
  virtual void open_and_start() = 0;
  // Stops every device (the base first, with a zero twist) and releases them. Never throws.
  virtual void stop_and_close() noexcept = 0;

  // Device name -> "running", or its state and why ("stale: no valid packet for 300 ms"), plus
  // what the device says of itself (firmware, battery, scan rate) after a "; ".
  virtual std::map<std::string, std::string> states() const = 0;
  // "" while every device runs; else the first that does not, by name, state and reason.
  std::string fault() const;
  // Whether the supervisor may keep pinging systemd's watchdog. The simulator: only while every
  // device runs (a failed simulator is a failed daemon). Real drivers: while every device is
  // started, even stale or failed — the control loop already holds the robot, and the drivers
  // reconnect by themselves; withholding the watchdog would make systemd kill cmnd two seconds
  // into an unplug, and the restart would then fail on the missing port.
  virtual bool watchdog_ok() const { return fault().empty(); }
  // Clears the devices' latched errors (an ODrive axis error) so the robot may move again.
  virtual void clear_faults() {}
  // Counters for `metrics` (deadman trips, bad checksums, resyncs, reconnects, bus busy).
  virtual nlohmann::json metrics() const = 0;

 protected:
  // The devices fault() looks at, in order.
  virtual std::vector<const hal::Device*> all() const = 0;
};

// "running" or "<state>: <fault>" for one device.
std::string state_text(const hal::Device& d);

}  // namespace cmn::daemon
