#pragma once
// Limits and gains of the motion controllers (pivot, forward, timed twist). Defaults are the
// thesis's (seed §2.6.1; thesis config: linear 0.05..0.3 m/s, angular 0.2..1.0 rad/s, pivot
// tolerance 0.5 degrees, forward tolerance 0.01 m); the ramps are ours, in physical units, so that
// acceleration no longer depends on the loop rate (thesis_code_study §7.14).
//
// Cold path: built and validated at configure time, copied into the controllers, never read from
// a config file on the control thread.

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn::rt {

struct ControllerParams {
  // Speed limits. Below the minimum the motors stall (seed §2.6.1.1), so a moving controller never
  // commands less: the minimum is a step, the ramps act between minimum and maximum.
  double min_linear_mps = 0.05;
  double max_linear_mps = 0.3;
  double min_angular_radps = 0.2;
  double max_angular_radps = 1.0;

  // Acceleration limits of the ramps (speed change per second).
  double linear_accel_mps2 = 0.5;
  double angular_accel_radps2 = 2.0;

  // Pivot: done when within tolerance of the target yaw for pivot_settle_s.
  double pivot_tolerance_rad = 0.5 * std::numbers::pi / 180.0;
  double pivot_settle_s = 0.1;
  // Below this remaining angle the angular speed falls linearly from max towards min.
  double pivot_slowdown_rad = 0.5;
  // Passing the target by more than this counts as an overturn (reported). Any pass beyond the
  // tolerance halts the spin and turns back at min speed; >= pivot_tolerance_rad.
  double overturn_margin_rad = 0.5 * std::numbers::pi / 180.0;
  // After this many overturns the pivot gives up (zero, reported as a timeout): on a plant whose
  // coasting at min speed exceeds twice the tolerance, turning back would go on for ever.
  int max_overturns = 3;
  // A pivot fails with a timeout after |initial error| / min_angular_radps + this.
  double pivot_timeout_margin_s = 5.0;

  // Forward: done when the distance travelled along the target heading is within tolerance of
  // (or beyond) the commanded distance.
  double forward_tolerance_m = 0.01;
  // Below this remaining distance the linear speed falls linearly from max towards min.
  double forward_slowdown_m = 0.1;
  // Heading hold while driving: angular = gain * heading error, clamped to the correction limit.
  double heading_gain_radps_per_rad = 2.0;
  double max_heading_correction_radps = 0.3;
  // A forward fails with a timeout after distance / min_linear_mps + this.
  double forward_timeout_margin_s = 5.0;

  // Throws std::invalid_argument("controller params: FIELD = VALUE: REASON") on the first bad field.
  void validate() const;
};

namespace detail {

[[noreturn]] inline void throw_bad_param(const char* field, double value, const char* reason) {
  throw std::invalid_argument(std::string("controller params: ") + field + " = " +
                              std::to_string(value) + ": " + reason);
}

inline void require_positive(const char* field, double value) {
  if (!std::isfinite(value) || !(value > 0.0)) throw_bad_param(field, value, "must be finite and > 0");
}

inline void require_non_negative(const char* field, double value) {
  if (!std::isfinite(value) || value < 0.0) throw_bad_param(field, value, "must be finite and >= 0");
}

}  // namespace detail

inline void ControllerParams::validate() const {
  using detail::require_non_negative;
  using detail::require_positive;
  require_positive("min_linear_mps", min_linear_mps);
  require_positive("max_linear_mps", max_linear_mps);
  if (max_linear_mps < min_linear_mps) {
    detail::throw_bad_param("max_linear_mps", max_linear_mps, "must be >= min_linear_mps");
  }
  require_positive("min_angular_radps", min_angular_radps);
  require_positive("max_angular_radps", max_angular_radps);
  if (max_angular_radps < min_angular_radps) {
    detail::throw_bad_param("max_angular_radps", max_angular_radps, "must be >= min_angular_radps");
  }
  require_positive("linear_accel_mps2", linear_accel_mps2);
  require_positive("angular_accel_radps2", angular_accel_radps2);
  require_positive("pivot_tolerance_rad", pivot_tolerance_rad);
  if (pivot_tolerance_rad >= std::numbers::pi / 4.0) {
    detail::throw_bad_param("pivot_tolerance_rad", pivot_tolerance_rad, "must be < pi/4 (45 degrees)");
  }
  require_non_negative("pivot_settle_s", pivot_settle_s);
  require_positive("pivot_slowdown_rad", pivot_slowdown_rad);
  require_positive("overturn_margin_rad", overturn_margin_rad);
  if (overturn_margin_rad < pivot_tolerance_rad) {
    detail::throw_bad_param("overturn_margin_rad", overturn_margin_rad, "must be >= pivot_tolerance_rad");
  }
  if (max_overturns < 0) detail::throw_bad_param("max_overturns", max_overturns, "must be >= 0");
  require_non_negative("pivot_timeout_margin_s", pivot_timeout_margin_s);
  require_positive("forward_tolerance_m", forward_tolerance_m);
  require_positive("forward_slowdown_m", forward_slowdown_m);
  require_non_negative("heading_gain_radps_per_rad", heading_gain_radps_per_rad);
  require_non_negative("max_heading_correction_radps", max_heading_correction_radps);
  require_non_negative("forward_timeout_margin_s", forward_timeout_margin_s);
}

}  // namespace cmn::rt
