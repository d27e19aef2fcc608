#include "rt/controllers/pivot.hpp"

#include <cmath>

#include "estimators/pose.hpp"
#include "rt/controllers/ramp.hpp"

namespace cmn::rt {
namespace {

hal::TimeNs seconds_to_ns(double s) { return static_cast<hal::TimeNs>(std::llround(s * 1e9)); }

}  // namespace

void PivotController::start(hal::TimeNs now_ns, double yaw_rad, double target_yaw_rad,
                            double current_angular_radps) {
  target_yaw_rad_ = wrap_angle_rad(target_yaw_rad);
  last_yaw_rad_ = yaw_rad;
  remaining_rad_ = wrap_angle_rad(target_yaw_rad_ - yaw_rad);  // the shortest way
  direction_ = remaining_rad_ >= 0.0 ? 1 : -1;
  angular_radps_ = current_angular_radps;
  turning_back_ = false;
  inside_since_ns_ = -1;
  overturns_ = 0;
  const double budget_s =
      std::abs(remaining_rad_) / params_.min_angular_radps + params_.pivot_timeout_margin_s;
  deadline_ns_ = now_ns + seconds_to_ns(budget_s);
}

// Follows the yaw continuously (sum of wrapped increments), so a turn through ±pi or a wobble
// near 180 degrees never flips the sense of "remaining".
void PivotController::rt_track_yaw(double yaw_rad) {
  remaining_rad_ -= wrap_angle_rad(yaw_rad - last_yaw_rad_);
  last_yaw_rad_ = yaw_rad;
}

// Past the target (remaining has the opposite sign of the turn) by more than the tolerance: turn
// back at min speed instead of spinning on.
void PivotController::rt_check_overturn() {
  const double past_rad = -direction_ * remaining_rad_;
  if (past_rad <= params_.pivot_tolerance_rad) return;
  direction_ = -direction_;
  turning_back_ = true;
  if (past_rad > params_.overturn_margin_rad) ++overturns_;
}

PivotOutput PivotController::rt_update(hal::TimeNs now_ns, double yaw_rad, double dt_s) {
  rt_track_yaw(yaw_rad);
  if (std::abs(remaining_rad_) <= params_.pivot_tolerance_rad) {
    if (inside_since_ns_ < 0) inside_since_ns_ = now_ns;
    angular_radps_ = 0.0;
    const bool settled = now_ns - inside_since_ns_ >= seconds_to_ns(params_.pivot_settle_s);
    return {0.0, settled ? MotionStatus::kDone : MotionStatus::kRunning};
  }
  inside_since_ns_ = -1;
  if (now_ns >= deadline_ns_) {
    angular_radps_ = 0.0;
    return {0.0, MotionStatus::kTimeout};
  }
  rt_check_overturn();
  if (overturns_ > static_cast<std::uint32_t>(params_.max_overturns)) {
    angular_radps_ = 0.0;
    return {0.0, MotionStatus::kTimeout};
  }
  const double target_speed =
      turning_back_ ? params_.min_angular_radps
                    : rt_profile_speed(std::abs(remaining_rad_), params_.pivot_slowdown_rad,
                                       params_.min_angular_radps, params_.max_angular_radps);
  angular_radps_ = rt_ramped_speed(angular_radps_, direction_, target_speed,
                                   params_.angular_accel_radps2 * dt_s, params_.min_angular_radps);
  return {angular_radps_, MotionStatus::kRunning};
}

}  // namespace cmn::rt
