#include "hal/mock/unicycle_plant.hpp"

#include <cmath>

namespace cmn::hal::mock {

void UnicyclePlant::rt_advance_to(TimeNs now_ns, const Twist& twist) noexcept {
  const Twist t{std::isfinite(twist.linear_mps) ? twist.linear_mps : 0.0,
                std::isfinite(twist.angular_radps) ? twist.angular_radps : 0.0};
  if (started_ && now_ns > last_ns_) {
    const double dt_s = static_cast<double>(now_ns - last_ns_) * 1e-9;
    const double turn = t.angular_radps * dt_s;
    const double half = 0.5 * turn;
    const double sinc = std::abs(half) < 1e-4 ? 1.0 - half * half / 6.0 : std::sin(half) / half;
    const double chord = t.linear_mps * dt_s * sinc;
    const double heading = pose_.yaw_rad + half;
    pose_.position_m += chord * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    pose_.yaw_rad = wrap_angle_rad(pose_.yaw_rad + turn);
  }
  if (!started_ || now_ns > last_ns_) last_ns_ = now_ns;
  started_ = true;
  standing_ = t;
}

BaseState UnicyclePlant::rt_state() const noexcept {
  BaseState s;
  s.odom.stamp_ns = last_ns_;
  s.odom.x_m = pose_.x();
  s.odom.y_m = pose_.y();
  s.odom.yaw_rad = pose_.yaw_rad;
  s.odom.linear_mps = standing_.linear_mps;
  s.odom.angular_radps = standing_.angular_radps;
  return s;
}

}  // namespace cmn::hal::mock
