#include "hal/types.hpp"

#include <algorithm>

namespace cmn::hal {

Scan to_scan(const ScanSample& s) {
  Scan out;
  out.stamp_s = static_cast<double>(s.stamp_ns) * 1e-9;
  out.range_min_m = s.range_min_m;
  out.range_max_m = s.range_max_m;
  const std::size_t n = std::min<std::size_t>(s.beams, kMaxScanBeams);
  out.angles_rad.assign(s.angles_rad.begin(), s.angles_rad.begin() + static_cast<std::ptrdiff_t>(n));
  out.ranges_m.assign(s.ranges_m.begin(), s.ranges_m.begin() + static_cast<std::ptrdiff_t>(n));
  return out;
}

ScanSample to_sample(const Scan& scan, TimeNs stamp_ns) {
  ScanSample s;
  s.stamp_ns = stamp_ns;
  s.range_min_m = scan.range_min_m;
  s.range_max_m = scan.range_max_m;
  const std::size_t n = std::min({scan.angles_rad.size(), scan.ranges_m.size(), kMaxScanBeams});
  s.beams = static_cast<std::uint32_t>(n);
  std::copy_n(scan.angles_rad.begin(), n, s.angles_rad.begin());
  std::copy_n(scan.ranges_m.begin(), n, s.ranges_m.begin());
  return s;
}

const char* device_state_name(DeviceState s) {
  switch (s) {
    case DeviceState::kClosed: return "closed";
    case DeviceState::kOpen: return "open";
    case DeviceState::kRunning: return "running";
    case DeviceState::kStale: return "stale";
    case DeviceState::kFailed: return "failed";
  }
  return "?";
}

}  // namespace cmn::hal
