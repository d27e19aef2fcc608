#pragma once
// The reactive obstacle stop: may the robot move along its x axis (forward, or backward for a
// twist that backs up) for the next period? Sized by the robot, not by the map: any valid return
// inside the footprint corridor ahead trips it, however small the thing that made it.
//
//   corridor: 0 < x * direction <= reach,  |y| <= radius + margin      (robot frame, at the scan)
//   reach:    radius + margin + speed^2 / (2 * decel) + speed * (latency + scan age)
//
// The stopping distance grows with the speed the robot has now; the latency covers the loop
// period, the driver and the base's firmware; the scan's age covers how far the robot moved
// since the scan was taken. Fail closed before anything else: no scan, a scan older than
// max_scan_age_s, or a scan whose sector in the direction of travel is blind
// (estimators/scan_coverage.hpp) forbid the move. The localization's "wall ahead" (the occupied
// share of the block ahead in the local grid) is the navigator's, not this.
//
// Threads: construct on any thread; rt_check() on the control thread (pure, no allocation,
// locking or I/O).

#include <cstdint>
#include <limits>

#include "estimators/scan_coverage.hpp"
#include "hal/types.hpp"

namespace cmn::rt {

struct ObstacleStopParams {
  double robot_radius_m = 0.18;   // (0, 1]: the footprint
  double margin_m = 0.03;         // [0, 0.3]: added to the radius at the sides and ahead
  double decel_mps2 = 0.5;        // (0, 10]: the braking the stopping distance assumes
  double latency_s = 0.05;        // [0, 1]: from a scan's arrival to the base obeying a zero twist
  double max_scan_age_s = 0.25;   // (0, 1]: an older scan forbids motion
  ScanCoverageParams coverage;    // the sector that must be seen, in the direction of travel

  // Throws std::invalid_argument("obstacle stop params: FIELD = VALUE: REASON").
  void validate() const;
};

enum class ForwardVerdict : std::uint8_t {
  kClear,        // the move is allowed
  kObstacle,     // a valid return inside the corridor
  kScanStale,    // the latest scan is too old (or stamped in the future by more than the age)
  kNoScan,       // no scan yet
  kScanInvalid,  // the sector in the direction of travel holds too few valid returns
};
const char* forward_verdict_name(ForwardVerdict v);

struct ObstacleCheck {
  ForwardVerdict verdict = ForwardVerdict::kNoScan;
  double reach_m = 0.0;  // how far ahead of the centre the corridor reached
  // The nearest valid return ahead within the corridor's width (any distance), for status.
  double nearest_m = std::numeric_limits<double>::infinity();
  int valid_returns = 0;  // in the sector of travel
  bool forward_allowed() const { return verdict == ForwardVerdict::kClear; }
};

class ObstacleStop {
 public:
  // Validates (throws std::invalid_argument).
  explicit ObstacleStop(const ObstacleStopParams& params);

  // The verdict for moving `backward` (false: forward) at speed_mps (>= 0, the larger of the
  // measured and the commanded speed) with the latest scan (nullptr or stamp 0: none) at now_ns.
  ObstacleCheck rt_check(hal::TimeNs now_ns, const hal::ScanSample* scan, double speed_mps,
                         bool backward = false) const;

  // The corridor's reach at that speed and scan age.
  double reach_m(double speed_mps, double scan_age_s) const;

  const ObstacleStopParams& params() const { return params_; }

 private:
  ObstacleStopParams params_;
};

}  // namespace cmn::rt
