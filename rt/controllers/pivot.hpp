#pragma once
// In-place pivot to an ABSOLUTE yaw in the odometry frame (seed §2.6.1.1): commanding the yaw of
// a cardinal direction rather than "90 degrees more" keeps turn errors from adding up.
//
// The law, the same for left and right turns: turn the shortest way (through ±pi); angular
// speed max far from the target, falling linearly to min over the last pivot_slowdown_rad,
// acceleration-limited in between, never below min while moving. Inside the tolerance it
// commands zero and reports done once it has stayed inside for pivot_settle_s. Passing the target
// by more than the tolerance halts the spin and turns back at min speed (the thesis halted and
// left the error in place); a pass by more than overturn_margin_rad is counted as an overturn.
// Fails with a timeout after |initial error| / min_angular_radps + pivot_timeout_margin_s, or
// once it has overturned more than max_overturns times.
//
// Threads: start() and rt_update() run on the control thread; no allocation, locking or I/O.

#include <cstdint>

#include "hal/types.hpp"
#include "rt/controllers/motion_status.hpp"
#include "rt/controllers/params.hpp"

namespace cmn::rt {

struct PivotOutput {
  double angular_radps = 0.0;
  MotionStatus status = MotionStatus::kRunning;
};

class PivotController {
 public:
  explicit PivotController(const ControllerParams& params) : params_(params) {}

  // Begins a pivot from the current yaw (odometry frame) to target_yaw_rad. Both must be finite.
  // `current_angular_radps` is what was last commanded, the start of the ramp.
  void start(hal::TimeNs now_ns, double yaw_rad, double target_yaw_rad,
             double current_angular_radps = 0.0);

  // One control period: the angular speed to command for the measured yaw (finite), dt_s since
  // the previous period (>= 0).
  PivotOutput rt_update(hal::TimeNs now_ns, double yaw_rad, double dt_s);

  double target_yaw_rad() const { return target_yaw_rad_; }
  // Signed angle still to turn (target - yaw, continuous through ±pi during the turn).
  double remaining_rad() const { return remaining_rad_; }
  // Passes beyond the target by more than overturn_margin_rad in this pivot.
  std::uint32_t overturns() const { return overturns_; }

 private:
  void rt_track_yaw(double yaw_rad);
  void rt_check_overturn();

  ControllerParams params_;
  double target_yaw_rad_ = 0.0;
  double last_yaw_rad_ = 0.0;
  double remaining_rad_ = 0.0;   // unwrapped: the turn is followed continuously, not re-wrapped
  double angular_radps_ = 0.0;   // last command
  int direction_ = 1;            // +1 left (counter-clockwise), -1 right
  bool turning_back_ = false;    // after passing the target: min speed only
  hal::TimeNs deadline_ns_ = 0;
  hal::TimeNs inside_since_ns_ = -1;  // first period inside the tolerance, -1 when outside
  std::uint32_t overturns_ = 0;
};

}  // namespace cmn::rt
