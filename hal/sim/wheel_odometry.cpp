#include "hal/sim/wheel_odometry.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

void require_sigma(double v, const std::string& key) {
  if (std::isfinite(v) && v >= 0.0) return;
  std::ostringstream msg;
  msg << "WheelOdometry: " << key << " = " << v << ": must be finite and >= 0";
  throw std::invalid_argument(msg.str());
}

double sinc(double x) {
  if (std::abs(x) < 1e-4) return 1.0 - x * x / 6.0;
  return std::sin(x) / x;
}

}  // namespace

WheelOdometry::WheelOdometry(const OdometryNoiseParams& params, std::uint64_t seed)
    : params_(params), rng_(seed) {
  require_sigma(params.distance_scale_sigma, "odometry.distance_scale_sigma");
  require_sigma(params.yaw_drift_sigma_rad_per_rad, "odometry.yaw_drift_sigma_rad_per_rad");
  require_sigma(params.yaw_drift_sigma_rad_per_m, "odometry.yaw_drift_sigma_rad_per_m");
  reset();
}

void WheelOdometry::reset() {
  pose_ = Pose2();
  scale_ = 1.0 + params_.distance_scale_sigma * normal_(rng_);
  linear_mps_ = 0.0;
  angular_radps_ = 0.0;
}

// The same exact arc as WorldSim::drive, so zero noise reproduces the truth's motion.
void WheelOdometry::integrate(const MoveResult& wheel_motion, double dt_s) {
  const double turn_draw = normal_(rng_);
  const double drive_draw = normal_(rng_);
  if (!std::isfinite(wheel_motion.distance_m) || !std::isfinite(wheel_motion.turned_rad)) return;
  const double distance_m = wheel_motion.distance_m * scale_;
  const double turn_rad =
      wheel_motion.turned_rad +
      params_.yaw_drift_sigma_rad_per_rad * std::sqrt(std::abs(wheel_motion.turned_rad)) *
          turn_draw +
      params_.yaw_drift_sigma_rad_per_m * std::sqrt(std::abs(wheel_motion.distance_m)) *
          drive_draw;
  const double half = 0.5 * turn_rad;
  const double heading = pose_.yaw_rad + half;
  const double chord = distance_m * sinc(half);
  pose_.position_m += chord * Eigen::Vector2d(std::cos(heading), std::sin(heading));
  pose_.yaw_rad = wrap_angle_rad(pose_.yaw_rad + turn_rad);
  const bool timed = std::isfinite(dt_s) && dt_s > 0.0;
  linear_mps_ = timed ? distance_m / dt_s : 0.0;
  angular_radps_ = timed ? turn_rad / dt_s : 0.0;
}

const Pose2& WheelOdometry::pose() const { return pose_; }
double WheelOdometry::linear_mps() const { return linear_mps_; }
double WheelOdometry::angular_radps() const { return angular_radps_; }
double WheelOdometry::distance_scale() const { return scale_; }

}  // namespace cmn
