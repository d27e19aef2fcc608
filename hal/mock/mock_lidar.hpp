#pragma once
// A scriptable hal::Lidar for tests: replays scans from a list (by stamp, mock/replay.hpp) or
// from a callback of time, and can be told to go stale or fail. A stale or failed LiDAR stops
// producing: it keeps serving the scan of the moment it stopped (old stamp), as a real driver's
// latest-value slot would.
//
// Threads: lifecycle and injections from the owner (test) thread; rt_latest_scan and state()
// from any thread (the list replay mutates nothing; a callback must be safe to call from the
// threads that read, and must not allocate where the test counts allocations).

#include <functional>
#include <string>
#include <vector>

#include "hal/devices.hpp"
#include "hal/mock/mock_clock.hpp"
#include "hal/mock/mock_lifecycle.hpp"

namespace cmn::hal::mock {

class MockLidar final : public Lidar {
 public:
  // Fills `out` with the scan at time t; false for none.
  using ScanFn = std::function<bool(TimeNs t_ns, ScanSample& out)>;

  // Stamps non-decreasing, else std::invalid_argument.
  MockLidar(std::string name, std::vector<ScanSample> scans, ClockFn clock);
  MockLidar(std::string name, ScanFn scan_at, ClockFn clock);

  void open() override { life_.open(); }
  void start() override { life_.start(); }
  void stop() noexcept override { life_.stop(); }
  void close() noexcept override { life_.close(); }
  DeviceState state() const noexcept override { return life_.state(); }
  std::string name() const override { return life_.name(); }
  // False before the first scan and while not started.
  bool rt_latest_scan(ScanSample& out) noexcept override;

  MockLifecycle& lifecycle() { return life_; }  // fail_next_open, go_stale, fail

 private:
  MockLifecycle life_;
  std::vector<ScanSample> scans_;
  ScanFn scan_at_;
};

}  // namespace cmn::hal::mock
