#pragma once
// The lifecycle every mock device shares, enforced as hal/devices.hpp states it, plus the faults
// a test injects. It also tells a device which time to replay at: the clock while producing, and
// the moment production stopped once a test made the device stale or failed (so a stale device
// keeps serving its last sample with its old stamp, as a real driver would).
//
// Threads: open/start/stop/close, fail_next_open and the injections from the owner (test)
// thread; state(), streaming(), session() and rt_replay_time() from any thread.

#include <atomic>
#include <cstdint>
#include <string>

#include "hal/devices.hpp"
#include "hal/mock/mock_clock.hpp"

namespace cmn::hal::mock {

class MockLifecycle {
 public:
  MockLifecycle(std::string name, ClockFn clock);

  // HalError "<name>: start() called in state closed; call open() first" and the like.
  void open();
  void start();
  void stop() noexcept;
  void close() noexcept;  // also clears the injected stale / failure

  DeviceState state() const noexcept;
  bool streaming() const noexcept;  // started and not stopped: kRunning, kStale or kFailed
  bool producing() const noexcept;  // kRunning
  std::uint64_t session() const noexcept;  // how many times start() succeeded
  TimeNs rt_replay_time() const noexcept;
  TimeNs now_ns() const noexcept;
  const std::string& name() const noexcept;

  // The next open() throws HalError(<name>: <reason>), once.
  void fail_next_open(const std::string& reason);
  // Stop producing: state kStale until go_stale(false) (which resumes at the clock).
  void go_stale(bool stale) noexcept;
  // Stop producing: state kFailed, latched until close().
  void fail() noexcept;

 private:
  void freeze() noexcept;

  std::string name_;
  ClockFn clock_;
  std::string open_error_;  // owner thread
  std::atomic<DeviceState> lifecycle_{DeviceState::kClosed};  // kClosed, kOpen or kRunning
  std::atomic<bool> stale_{false}, failed_{false};
  std::atomic<TimeNs> frozen_ns_{0};
  std::atomic<std::uint64_t> session_{0};
};

}  // namespace cmn::hal::mock
