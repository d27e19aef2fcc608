#pragma once
// A twist held until a deadline, for the continuous mode (pure pursuit sends one every worker
// iteration): clamped to the speed limits, reached through the acceleration ramps, and zero from
// the deadline on, where it reports done. Unlike pivot and forward there is no minimum speed: a
// twist is the planner's own choice, and 0 must mean stop.
//
// Threads: start() and rt_update() run on the control thread; no allocation, locking or I/O.

#include <algorithm>
#include <cmath>

#include "hal/types.hpp"
#include "rt/controllers/motion_status.hpp"
#include "rt/controllers/params.hpp"

namespace cmn::rt {

struct TwistOutput {
  hal::Twist twist;
  MotionStatus status = MotionStatus::kRunning;
};

class TimedTwistController {
 public:
  explicit TimedTwistController(const ControllerParams& params) : params_(params) {}

  // Holds (linear_mps, angular_radps) (finite) for duration_s (finite, > 0) from now_ns, ramping
  // from `current` (what was last commanded).
  void start(hal::TimeNs now_ns, double linear_mps, double angular_radps, double duration_s,
             const hal::Twist& current = {}) {
    goal_.linear_mps = std::clamp(linear_mps, -params_.max_linear_mps, params_.max_linear_mps);
    goal_.angular_radps =
        std::clamp(angular_radps, -params_.max_angular_radps, params_.max_angular_radps);
    command_ = current;
    deadline_ns_ = now_ns + static_cast<hal::TimeNs>(std::llround(duration_s * 1e9));
  }

  // One control period, dt_s (>= 0) since the previous one.
  TwistOutput rt_update(hal::TimeNs now_ns, double dt_s) {
    if (now_ns >= deadline_ns_) {
      command_ = {};
      return {command_, MotionStatus::kDone};
    }
    command_.linear_mps = rt_slew(command_.linear_mps, goal_.linear_mps, params_.linear_accel_mps2 * dt_s);
    command_.angular_radps =
        rt_slew(command_.angular_radps, goal_.angular_radps, params_.angular_accel_radps2 * dt_s);
    return {command_, MotionStatus::kRunning};
  }

  // What was actually sent after the safety limits (the obstacle stop may hold linear at 0), so
  // the ramp continues from there when the limit lifts instead of jumping.
  void rt_note_sent(const hal::Twist& sent) { command_ = sent; }

  const hal::Twist& goal() const { return goal_; }
  hal::TimeNs deadline_ns() const { return deadline_ns_; }

 private:
  static double rt_slew(double from, double to, double max_step) {
    return from + std::clamp(to - from, -max_step, max_step);
  }

  ControllerParams params_;
  hal::Twist goal_;
  hal::Twist command_;  // last output
  hal::TimeNs deadline_ns_ = 0;
};

}  // namespace cmn::rt
