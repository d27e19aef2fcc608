#pragma once
// The speed profile shared by the pivot and the forward controller (seed §2.6.1: ramp up from
// rest, ramp down near the end, never below the motors' minimum). Same law for either sign of
// motion: everything here works on magnitudes, so a left turn and a right turn are mirror images
// (the thesis tested the signed angle and ran right turns at min speed, thesis_code_study §7.12).
// Control thread: plain arithmetic, no allocation.

#include <algorithm>
#include <cmath>

namespace cmn::rt {

// Target speed magnitude for `remaining` (>= 0) to go: max far away, falling linearly to min
// over the last `slowdown` (> 0).
inline double rt_profile_speed(double remaining, double slowdown, double min_speed,
                               double max_speed) {
  return std::clamp(max_speed * remaining / slowdown, min_speed, max_speed);
}

// The signed speed to command this tick in `direction` (+1 or -1): `previous` moved towards
// direction * target by at most max_step (the acceleration limit), then raised to min_speed in
// `direction` when slower or reversed: starting from rest or turning back is a step to min speed.
inline double rt_ramped_speed(double previous, int direction, double target, double max_step,
                              double min_speed) {
  const double goal = direction * target;
  const double slewed = previous + std::clamp(goal - previous, -max_step, max_step);
  return direction * std::max(direction * slewed, min_speed);
}

}  // namespace cmn::rt
