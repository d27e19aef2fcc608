#pragma once
// SE(2) pose on Eigen: position in metres, yaw in radians (0 = +x, counter-clockwise positive).

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace cmn {

// Wraps an angle to [-pi, pi).
inline double wrap_angle_rad(double a) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  a = std::fmod(a + std::numbers::pi, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  return a - std::numbers::pi;
}

struct Pose2 {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;

  Pose2() = default;
  Pose2(double x_m, double y_m, double yaw) : position_m(x_m, y_m), yaw_rad(wrap_angle_rad(yaw)) {}

  double x() const { return position_m.x(); }
  double y() const { return position_m.y(); }

  Eigen::Matrix2d rotation() const {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    Eigen::Matrix2d r;
    r << c, -s, s, c;
    return r;
  }

  // A point given in this pose's frame, expressed in the parent frame.
  Eigen::Vector2d transform(const Eigen::Vector2d& p_local) const {
    return rotation() * p_local + position_m;
  }

  // this ∘ other: `other` is expressed in this pose's frame.
  Pose2 operator*(const Pose2& other) const {
    Pose2 out;
    out.position_m = transform(other.position_m);
    out.yaw_rad = wrap_angle_rad(yaw_rad + other.yaw_rad);
    return out;
  }

  Pose2 inverse() const {
    Pose2 out;
    out.position_m = -(rotation().transpose() * position_m);
    out.yaw_rad = wrap_angle_rad(-yaw_rad);
    return out;
  }

  // The motion from this pose to `to`, expressed in this pose's frame (odometry delta).
  Pose2 between(const Pose2& to) const { return inverse() * to; }
};

}  // namespace cmn
