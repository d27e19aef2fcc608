#pragma once
// A noise-free unicycle for closed-loop controller tests on MockBase: it integrates the standing
// twist exactly (along arcs) between calls and reports its pose as odometry.
//
// Threads: one thread (the control thread, through MockBase). Never allocates.

#include "estimators/pose.hpp"
#include "hal/types.hpp"

namespace cmn::hal::mock {

class UnicyclePlant {
 public:
  explicit UnicyclePlant(const Pose2& start = Pose2()) : pose_(start) {}

  // Integrates `twist` from the previous call's time to now_ns (the first call only sets the
  // time; a clock that goes back integrates nothing). A non-finite twist counts as zero.
  void rt_advance_to(TimeNs now_ns, const Twist& twist) noexcept;
  // The odometry: pose, the standing twist's velocities and the time of the last advance.
  BaseState rt_state() const noexcept;
  const Pose2& pose() const noexcept { return pose_; }

 private:
  Pose2 pose_;
  Twist standing_;
  TimeNs last_ns_ = 0;
  bool started_ = false;
};

}  // namespace cmn::hal::mock
