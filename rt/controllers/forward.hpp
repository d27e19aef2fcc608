#pragma once
// Drive forward a given distance along a cardinal yaw (seed §2.6.1.2), from the odometry pose at
// start. Linear speed max far from the end, falling linearly to min over the last
// forward_slowdown_m, acceleration-limited in between and never below min while moving. The
// heading is held on the target yaw by a proportional angular term (clamped), so braking or a
// caster's drag does not leave the robot off the grid's axes. Distance travelled is the
// projection of the displacement on the target heading: that is what the filter's prediction
// wants. Done when the remaining distance is within forward_tolerance_m (or overshot); fails with
// a timeout after distance / min_linear_mps + forward_timeout_margin_s. The obstacle stop ends a
// forward from outside (ControlStep reports it blocked with travelled_m()). The heading hold is
// a trim, not a turn: pivot to the yaw first, or a large error drives an arc.
//
// Threads: start() and rt_update() run on the control thread; no allocation, locking or I/O.

#include "hal/types.hpp"
#include "rt/controllers/motion_status.hpp"
#include "rt/controllers/params.hpp"

namespace cmn::rt {

// A planar pose in the controllers' odometry frame.
struct PlanarPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct ForwardOutput {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
  MotionStatus status = MotionStatus::kRunning;
};

class ForwardController {
 public:
  explicit ForwardController(const ControllerParams& params) : params_(params) {}

  // Begins driving distance_m (finite, >= 0) along target_yaw_rad (finite) from `pose`.
  // `current_linear_mps` is what was last commanded, the start of the ramp.
  void start(hal::TimeNs now_ns, const PlanarPose& pose, double distance_m, double target_yaw_rad,
             double current_linear_mps = 0.0);

  // One control period for the measured pose (finite), dt_s since the previous one (>= 0).
  ForwardOutput rt_update(hal::TimeNs now_ns, const PlanarPose& pose, double dt_s);

  double target_yaw_rad() const { return target_yaw_rad_; }
  double distance_m() const { return distance_m_; }
  // Displacement since start projected on the target heading (as of the last rt_update).
  double travelled_m() const { return travelled_m_; }
  double remaining_m() const { return distance_m_ - travelled_m_; }

 private:
  double rt_heading_hold_radps(double yaw_rad) const;

  ControllerParams params_;
  PlanarPose start_;
  double distance_m_ = 0.0;
  double target_yaw_rad_ = 0.0;
  double heading_x_ = 1.0, heading_y_ = 0.0;  // unit vector of the target yaw
  double travelled_m_ = 0.0;
  double linear_mps_ = 0.0;  // last command
  hal::TimeNs deadline_ns_ = 0;
};

}  // namespace cmn::rt
