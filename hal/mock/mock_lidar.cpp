#include "hal/mock/mock_lidar.hpp"

#include <stdexcept>
#include <utility>

#include "hal/mock/replay.hpp"

namespace cmn::hal::mock {

MockLidar::MockLidar(std::string name, std::vector<ScanSample> scans, ClockFn clock)
    : life_(std::move(name), std::move(clock)), scans_(std::move(scans)) {
  require_sorted_by_stamp(scans_, "MockLidar " + life_.name());
}

MockLidar::MockLidar(std::string name, ScanFn scan_at, ClockFn clock)
    : life_(std::move(name), std::move(clock)), scan_at_(std::move(scan_at)) {
  if (!scan_at_) throw std::invalid_argument("MockLidar " + life_.name() + ": empty scan callback");
}

bool MockLidar::rt_latest_scan(ScanSample& out) noexcept {
  if (!life_.streaming()) return false;
  const TimeNs t = life_.rt_replay_time();
  if (scan_at_) return scan_at_(t, out);
  const ScanSample* latest = latest_at(scans_, t);
  if (latest == nullptr) return false;
  out = *latest;
  return true;
}

}  // namespace cmn::hal::mock
