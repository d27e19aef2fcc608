#pragma once
// Wheel odometry of the simulated robot: integrates the motion the simulated wheels actually
// made (WorldSim::drive's MoveResult) with the odometry's own errors, so it drifts from the
// truth as on a real robot. The pose is in the odometry frame: the zero pose at construction or
// at the last reset(), x forward, y left, yaw counter-clockwise.
//
// Error model (what a real base gets wrong):
//  - distance scale: every counted distance is scaled by 1 + e, e ~ N(0, distance_scale_sigma)
//    drawn once at construction and at every reset() (a wheel-radius calibration error);
//  - heading random walk per radian turned: the yaw error after turning A radians (either way)
//    has sigma yaw_drift_sigma_rad_per_rad * sqrt(A / 1 rad) (wheel-base error, scrub);
//  - heading random walk per metre driven: sigma yaw_drift_sigma_rad_per_m * sqrt(d / 1 m).
// With all three zero the pose is exactly the truth's motion since the reset (both integrate
// each step along the same exact arc). Deterministic per seed: all draws from its own generator.
//
// Threads: a value type; one thread (the physics thread or a lockstep caller) at a time.

#include <cstdint>
#include <random>

#include "estimators/pose.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn {

struct OdometryNoiseParams {
  double distance_scale_sigma = 0.01;        // >= 0, fraction (1% wheel-radius error)
  double yaw_drift_sigma_rad_per_rad = 0.01;  // >= 0, rad after 1 rad turned
  double yaw_drift_sigma_rad_per_m = 0.005;   // >= 0, rad after 1 m driven
};

class WheelOdometry {
 public:
  // Throws std::invalid_argument naming the key for a negative or non-finite sigma.
  WheelOdometry(const OdometryNoiseParams& params, std::uint64_t seed);

  // Adds one step of wheel motion that took dt_s seconds (dt_s > 0 sets the velocities; other
  // values leave them at 0). Draws two normals per call, whatever the motion.
  void integrate(const MoveResult& wheel_motion, double dt_s);
  // Back to the zero pose with a fresh distance scale error.
  void reset();

  const Pose2& pose() const;
  double linear_mps() const;   // of the last step, as the odometry counted it
  double angular_radps() const;
  double distance_scale() const;  // 1 + the current scale error

 private:
  OdometryNoiseParams params_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Pose2 pose_;
  double scale_ = 1.0;
  double linear_mps_ = 0.0;
  double angular_radps_ = 0.0;
};

}  // namespace cmn
