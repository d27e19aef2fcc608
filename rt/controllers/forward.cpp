#include "rt/controllers/forward.hpp"

#include <algorithm>
#include <cmath>

#include "estimators/pose.hpp"
#include "rt/controllers/ramp.hpp"

namespace cmn::rt {

void ForwardController::start(hal::TimeNs now_ns, const PlanarPose& pose, double distance_m,
                              double target_yaw_rad, double current_linear_mps) {
  start_ = pose;
  distance_m_ = distance_m;
  target_yaw_rad_ = wrap_angle_rad(target_yaw_rad);
  heading_x_ = std::cos(target_yaw_rad_);
  heading_y_ = std::sin(target_yaw_rad_);
  travelled_m_ = 0.0;
  linear_mps_ = current_linear_mps;
  const double budget_s = distance_m / params_.min_linear_mps + params_.forward_timeout_margin_s;
  deadline_ns_ = now_ns + static_cast<hal::TimeNs>(std::llround(budget_s * 1e9));
}

double ForwardController::rt_heading_hold_radps(double yaw_rad) const {
  const double error_rad = wrap_angle_rad(target_yaw_rad_ - yaw_rad);
  const double limit = params_.max_heading_correction_radps;
  return std::clamp(params_.heading_gain_radps_per_rad * error_rad, -limit, limit);
}

ForwardOutput ForwardController::rt_update(hal::TimeNs now_ns, const PlanarPose& pose,
                                           double dt_s) {
  travelled_m_ = (pose.x_m - start_.x_m) * heading_x_ + (pose.y_m - start_.y_m) * heading_y_;
  const double remaining = remaining_m();
  if (remaining <= params_.forward_tolerance_m) {
    linear_mps_ = 0.0;
    return {0.0, 0.0, MotionStatus::kDone};
  }
  if (now_ns >= deadline_ns_) {
    linear_mps_ = 0.0;
    return {0.0, 0.0, MotionStatus::kTimeout};
  }
  const double target_speed = rt_profile_speed(remaining, params_.forward_slowdown_m,
                                               params_.min_linear_mps, params_.max_linear_mps);
  linear_mps_ = rt_ramped_speed(linear_mps_, 1, target_speed, params_.linear_accel_mps2 * dt_s,
                                params_.min_linear_mps);
  return {linear_mps_, rt_heading_hold_radps(pose.yaw_rad), MotionStatus::kRunning};
}

}  // namespace cmn::rt
