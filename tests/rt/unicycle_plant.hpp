#pragma once
// A small unicycle plant for closed-loop controller tests: integrates (v, w) over dt with optional
// scale errors, a yaw disturbance, an actuator delay (the yaw keeps going after a stop command)
// and a one-time coast at the first stop. Exact per-step integration (arc), so a straight run
// stays straight.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <deque>
#include <numbers>

#include "hal/types.hpp"

namespace cmn::testing {

struct UnicyclePlantParams {
  double linear_scale = 1.0;          // actual v = scale * commanded v (wheel slip, radius error)
  double angular_scale = 1.0;
  double angular_disturbance_radps = 0.0;  // added to w while the robot drives forward (drag)
  int delay_ticks = 0;                // the command takes effect this many steps later
  double coast_once_rad = 0.0;        // at the first stop after turning, the yaw slides on this far
};

class UnicyclePlant {
 public:
  explicit UnicyclePlant(UnicyclePlantParams p = {}, double x_m = 0.0, double y_m = 0.0,
                         double yaw_rad = 0.0)
      : p_(p), x_m_(x_m), y_m_(y_m), yaw_rad_(yaw_rad),
        pending_(static_cast<std::size_t>(p.delay_ticks > 0 ? p.delay_ticks : 0)) {}

  void step(const hal::Twist& cmd, double dt_s) {
    pending_.push_back(cmd);
    const hal::Twist applied = pending_.front();
    pending_.pop_front();
    double v = p_.linear_scale * applied.linear_mps;
    double w = p_.angular_scale * applied.angular_radps;
    if (v > 0.0) w += p_.angular_disturbance_radps;
    if (w == 0.0 && last_w_ != 0.0 && !coasted_ && p_.coast_once_rad > 0.0) {
      coast_left_rad_ = p_.coast_once_rad;
      coast_sign_ = last_w_ > 0.0 ? 1.0 : -1.0;
      coasted_ = true;
    }
    if (coast_left_rad_ > 0.0) {
      const double slide = std::min(coast_left_rad_, std::abs(last_w_) * dt_s);
      yaw_rad_ += coast_sign_ * slide;
      coast_left_rad_ -= slide;
    } else {
      last_w_ = w;
    }
    integrate(v, w, dt_s);
  }

  hal::BaseState base_state(hal::TimeNs stamp_ns) const {
    hal::BaseState s;
    s.odom.stamp_ns = stamp_ns;
    s.odom.x_m = x_m_;
    s.odom.y_m = y_m_;
    s.odom.yaw_rad = std::remainder(yaw_rad_, 2.0 * std::numbers::pi);
    return s;
  }

  double x_m() const { return x_m_; }
  double y_m() const { return y_m_; }
  double yaw_rad() const { return yaw_rad_; }  // unwrapped
  void set_yaw(double yaw_rad) { yaw_rad_ = yaw_rad; }

 private:
  void integrate(double v, double w, double dt_s) {
    if (std::abs(w) < 1e-12) {
      x_m_ += v * std::cos(yaw_rad_) * dt_s;
      y_m_ += v * std::sin(yaw_rad_) * dt_s;
    } else {
      const double yaw1 = yaw_rad_ + w * dt_s;
      x_m_ += v / w * (std::sin(yaw1) - std::sin(yaw_rad_));
      y_m_ -= v / w * (std::cos(yaw1) - std::cos(yaw_rad_));
      yaw_rad_ = yaw1;
      return;
    }
    yaw_rad_ += w * dt_s;
  }

  UnicyclePlantParams p_;
  double x_m_, y_m_, yaw_rad_;
  std::deque<hal::Twist> pending_;
  double last_w_ = 0.0;
  bool coasted_ = false;
  double coast_left_rad_ = 0.0;
  double coast_sign_ = 1.0;
};

}  // namespace cmn::testing
