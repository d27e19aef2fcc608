#pragma once
// The simulated world of cmn-sim (usable without threads): a ROS map (unknown = occupied), a
// disc robot, a 360-beam LiDAR by ray casting, noisy discrete actions, collisions that stop the
// robot. Deterministic per seed: every random draw comes from the simulator's own generator.
// The next issue drives it with the real controllers through a twist interface; the discrete
// actions here are the seam they replace.

#include <cstdint>
#include <random>
#include <vector>

#include "estimators/map_io/world_map.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"

namespace cmn {

struct LidarParams {
  int beams = 360;
  float range_min_m = 0.05f;
  float range_max_m = 12.0f;
  double range_noise_sigma_m = 0.02;
  double dropout_probability = 0.0;   // a beam returns nothing
};

struct ActionNoiseParams {
  double forward_fraction_sigma = 0.05;  // forward distance error, fraction of the commanded one
  double pivot_sigma_rad = 0.0523599;    // 3 degrees
  double yaw_drift_sigma_rad_per_m = 0.01;  // slow heading drift while driving
};

struct SimParams {
  double robot_radius_m = 0.18;
  LidarParams lidar;
  ActionNoiseParams noise;
  // Fraction of the world's small obstacles (connected occupied blobs under
  // invisible_max_area_m2) that the LiDAR does not see but the robot still collides with, as
  // tables whose tops are above the scan plane.
  double invisible_fraction = 0.0;
  double invisible_max_area_m2 = 1.0;
};

struct MoveResult {
  double distance_m = 0.0;  // what the robot actually travelled
  bool collided = false;    // stopped by an obstacle before the commanded distance
};

class WorldSim {
 public:
  // Throws std::invalid_argument for bad params or a world without room for the robot.
  WorldSim(const WorldMap& world, const SimParams& params, std::uint64_t seed);

  const Pose2& pose() const;
  void set_pose(const Pose2& p);
  // True when the robot's disc at (x, y) touches nothing.
  bool fits(double x_m, double y_m) const;
  // Distance in metres from (x, y) to the nearest obstacle (0 inside one).
  double clearance_m(double x_m, double y_m) const;

  // The LiDAR scan at the current pose, into `out` (reused, no allocation after the first).
  void scan(Scan& out);
  // Drive straight ahead `distance_m` (with noise); stops on contact.
  MoveResult forward(double distance_m);
  // Turn in place by `angle_rad` (counter-clockwise positive, with noise).
  void pivot(double angle_rad);

  std::mt19937_64& rng();
  const WorldMap& world() const;
};

}  // namespace cmn
