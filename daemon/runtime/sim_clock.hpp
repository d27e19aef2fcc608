#pragma once
// The loop clock of a daemon on `hal: sim`: the simulator's clock (SimRobot::now_ns, sim time in
// ns when time_scale != 1), slept on in real time. The control loop's deadlines and every stamp
// it compares (odometry and scan age) are then on one clock, whatever the time scale.

#include <ctime>

#include "hal/sim/sim_backend.hpp"
#include "rt/clock.hpp"

namespace cmn::daemon {

class SimLoopClock {
 public:
  SimLoopClock(const hal::sim::SimRobot& robot, double time_scale) : robot_(robot), time_scale_(time_scale) {}

  hal::TimeNs now_ns() const noexcept { return robot_.now_ns(); }

  // Converts the sim deadline to a CLOCK_MONOTONIC one from "now" on both clocks and sleeps to it
  // (absolute, so the time spent converting does not shift the wake-up).
  void sleep_until_ns(hal::TimeNs deadline_ns) noexcept {
    const hal::TimeNs sim_now = robot_.now_ns();
    if (deadline_ns <= sim_now) return;
    const double real_wait_ns = static_cast<double>(deadline_ns - sim_now) / time_scale_;
    mono_.sleep_until_ns(mono_.now_ns() + static_cast<hal::TimeNs>(real_wait_ns));
  }

 private:
  const hal::sim::SimRobot& robot_;
  double time_scale_;
  rt::MonotonicClock mono_;
};

}  // namespace cmn::daemon
