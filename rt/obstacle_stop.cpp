#include "rt/obstacle_stop.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn::rt {
namespace {

[[noreturn]] void throw_bad_param(const char* field, double value, const char* reason) {
  throw std::invalid_argument(std::string("obstacle stop params: ") + field + " = " +
                              std::to_string(value) + ": " + reason);
}

void require_in(const char* field, double v, double lo, bool lo_open, double hi) {
  const bool above = lo_open ? v > lo : v >= lo;
  if (!std::isfinite(v) || !above || v > hi) {
    throw_bad_param(field, v,
                    (std::string("must be in ") + (lo_open ? "(" : "[") + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]")
                        .c_str());
  }
}

}  // namespace

const char* forward_verdict_name(ForwardVerdict v) {
  switch (v) {
    case ForwardVerdict::kClear: return "clear";
    case ForwardVerdict::kObstacle: return "obstacle";
    case ForwardVerdict::kScanStale: return "scan_stale";
    case ForwardVerdict::kNoScan: return "no_scan";
    case ForwardVerdict::kScanInvalid: return "scan_invalid";
  }
  return "?";
}

void ObstacleStopParams::validate() const {
  require_in("robot_radius_m", robot_radius_m, 0.0, true, 1.0);
  require_in("margin_m", margin_m, 0.0, false, 0.3);
  require_in("decel_mps2", decel_mps2, 0.0, true, 10.0);
  require_in("latency_s", latency_s, 0.0, false, 1.0);
  require_in("max_scan_age_s", max_scan_age_s, 0.0, true, 1.0);
  if (const char* why = coverage.invalid_reason()) throw_bad_param("coverage", 0.0, why);
}

ObstacleStop::ObstacleStop(const ObstacleStopParams& params) : params_(params) { params_.validate(); }

double ObstacleStop::reach_m(double speed_mps, double scan_age_s) const {
  const double v = std::isfinite(speed_mps) ? std::abs(speed_mps) : 0.0;
  const double age = std::max(0.0, scan_age_s);
  return params_.robot_radius_m + params_.margin_m + v * v / (2.0 * params_.decel_mps2) +
         v * (params_.latency_s + age);
}

ObstacleCheck ObstacleStop::rt_check(hal::TimeNs now_ns, const hal::ScanSample* scan, double speed_mps,
                                     bool backward) const {
  ObstacleCheck c;
  if (scan == nullptr || scan->stamp_ns == 0) return c;  // kNoScan
  const double age_s = static_cast<double>(now_ns - scan->stamp_ns) * 1e-9;
  if (!(std::abs(age_s) <= params_.max_scan_age_s)) {
    c.verdict = ForwardVerdict::kScanStale;
    return c;
  }
  c.reach_m = reach_m(speed_mps, age_s);
  const double half_width_m = params_.robot_radius_m + params_.margin_m;
  const std::uint32_t beams = std::min<std::uint32_t>(scan->beams, hal::kMaxScanBeams);
  const double direction = backward ? -1.0 : 1.0;
  bool hit = false;
  for (std::uint32_t i = 0; i < beams; ++i) {
    const float r = scan->ranges_m[i];
    const float a = scan->angles_rad[i];
    if (!is_valid_return(r, scan->range_min_m, scan->range_max_m) || !std::isfinite(a)) continue;
    const double ahead_m = direction * r * std::cos(a);
    const double side_m = r * std::sin(a);
    if (ahead_m <= 0.0 || std::abs(side_m) > half_width_m) continue;
    c.nearest_m = std::min(c.nearest_m, ahead_m);
    hit = hit || ahead_m <= c.reach_m;
  }
  if (hit) {
    c.verdict = ForwardVerdict::kObstacle;
    return c;
  }
  const ScanCoverage cov =
      forward_coverage(scan->angles_rad.data(), scan->ranges_m.data(), beams, scan->range_min_m,
                       scan->range_max_m, params_.coverage, backward ? std::numbers::pi : 0.0);
  c.valid_returns = cov.valid_returns;
  c.verdict = cov.sufficient ? ForwardVerdict::kClear : ForwardVerdict::kScanInvalid;
  return c;
}

}  // namespace cmn::rt
