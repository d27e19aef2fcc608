#pragma once
// The simulated world of cmn-sim (usable without threads): a ROS map (unknown = occupied), a
// disc robot, a 360-beam LiDAR by ray casting, noisy discrete actions, collisions that stop the
// robot, and continuous unicycle physics (drive()) for the real-time backend
// (hal/sim/sim_backend.hpp). Deterministic per seed: every random draw comes from the
// simulator's own generators. The discrete path (scan, forward, pivot, rng) and the continuous
// one (drive) draw from two separate streams, so driving never changes a discrete trial.
//
// Geometry: every image pixel is a closed square; unknown and occupied pixels are obstacles, and
// so is everything outside the image. The LiDAR measures to the edge of the first visible
// obstacle pixel; `fits` is exact against the pixel squares.
//
// Threads: one WorldSim per thread. The const members touch no mutable state, so several threads
// may call them on one instance (each with its own generator for sample_free_pose).

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "estimators/map_io/world_map.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"

namespace cmn {

struct LidarParams {
  int beams = 360;                    // >= 4, equally spaced over 360 degrees from 0 (forward) CCW
  float range_min_m = 0.05f;          // >= 0, copied into the Scan
  float range_max_m = 12.0f;          // > range_min_m; a wall farther away gives no return (+inf)
  double range_noise_sigma_m = 0.02;  // >= 0, Gaussian noise added to the true range
  double dropout_probability = 0.0;   // [0, 1], a beam returns nothing (NaN)
};

struct ActionNoiseParams {
  double forward_fraction_sigma = 0.05;  // >= 0, forward distance error, fraction of the commanded one
  // >= 0, the error of a quarter-turn pivot (3 degrees); a pivot by angle a has sigma
  // pivot_sigma_rad * |a| / (pi / 2), so the small heading trims of a heading-hold loop stay small.
  double pivot_sigma_rad = 0.0523599;
  // >= 0, slow heading drift while driving: a random walk, so the drift after driving d metres
  // has sigma = yaw_drift_sigma_rad_per_m * sqrt(d / 1 m); the value is the sigma after 1 m.
  double yaw_drift_sigma_rad_per_m = 0.01;
};

// Continuous motion (drive()): how the wheels follow a twist and how their motion differs from
// the command. Defaults are in the spirit of ActionNoiseParams: a 1 m drive at 0.5 m/s is off by
// about 5% (the slow slip dominates; the per-step error averages out), a quarter turn by about
// 3 degrees, and the heading random-walks by 0.01 rad after 1 m.
struct PhysicsParams {
  double max_linear_mps = 0.7;        // (0, 100], the wheels' speed limit (Kobuki: 0.7 m/s)
  double max_angular_radps = 3.1416;  // (0, 100], the turn-rate limit (Kobuki: 180 deg/s)
  // >= 0, first-order time constant of the wheel speeds: motors do not jump to a new command.
  // 0 means the wheels take the (limited) command at once.
  double wheel_lag_s = 0.05;
  // >= 0, white scale error of each drive() step: the step's distance (turn) is scaled by
  // 1 + N(0, sigma), independently per step, so it averages out over many steps.
  double step_fraction_sigma = 0.02;
  double step_turn_fraction_sigma = 0.02;
  // >= 0, slow slip: a scale bias on distance (turn) that wanders as a first-order Gauss-Markov
  // process with this stationary sigma and correlation time slip_time_s. Over a motion much
  // shorter than slip_time_s it is nearly constant, so it is the error of one discrete-sized
  // action: 5% of a forward step, 3 deg / 90 deg = 0.0333 of a quarter turn.
  double linear_slip_sigma = 0.05;
  double angular_slip_sigma = 0.0333;
  double slip_time_s = 10.0;  // > 0
  // >= 0, heading random walk while driving, as ActionNoiseParams::yaw_drift_sigma_rad_per_m:
  // sigma = yaw_drift_sigma_rad_per_m * sqrt(d / 1 m) after d metres.
  double yaw_drift_sigma_rad_per_m = 0.01;
};

struct SimParams {
  double robot_radius_m = 0.18;  // > 0
  LidarParams lidar;
  ActionNoiseParams noise;
  PhysicsParams physics;
  // [0, 1]. Fraction of the world's small obstacles (8-connected occupied blobs of area at most
  // invisible_max_area_m2) that the LiDAR does not see but the robot still collides with, as
  // tables whose tops are above the scan plane. round(fraction x count) blobs are chosen at
  // construction, from the seed. Unknown pixels are never invisible.
  double invisible_fraction = 0.0;
  double invisible_max_area_m2 = 1.0;  // >= 0
};

struct MoveResult {
  double distance_m = 0.0;  // what the robot actually travelled (negative when driving backwards)
  bool collided = false;    // stopped by an obstacle before the commanded distance
  double turned_rad = 0.0;  // how far the heading actually turned (counter-clockwise positive)
};

// The wheels' current speeds as drive() tracks them (the actual motion, before the noise).
struct WheelSpeeds {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};

class WorldSim {
 public:
  // Copies the world, precomputes the clearance map and picks the invisible obstacles.
  // Throws std::invalid_argument naming the parameter and the reason for bad params or an empty
  // or inconsistent world, and "the world has no room for a robot of radius R m" when no pixel
  // centre fits the robot. The robot starts at pose() = the origin, which need not fit: place it
  // with set_pose (e.g. from sample_free_pose).
  WorldSim(const WorldMap& world, const SimParams& params, std::uint64_t seed);

  const Pose2& pose() const;
  // Any pose is accepted (yaw is wrapped), also one that does not fit; the LiDAR then reads 0 on
  // every beam if the centre is inside a visible obstacle, and forward() cannot move.
  void set_pose(const Pose2& p);
  // True when the robot's disc at (x, y) overlaps no obstacle pixel (touching is allowed) and
  // lies inside the image. Exact against the pixel squares.
  bool fits(double x_m, double y_m) const;
  // Distance in metres from (x, y) to the nearest obstacle (0 inside one or outside the image),
  // read from the precomputed map: the distance from the centre of the pixel containing (x, y) to
  // the nearest obstacle pixel's edge (exact along the axes, up to 0.21 px high on diagonals), so
  // within about one pixel of the exact value at (x, y). Use fits() for collisions.
  double clearance_m(double x_m, double y_m) const;

  // The LiDAR scan at the current pose, into `out` (reused, no allocation after the first).
  // Beam i is at angle i * 2 pi / beams in the robot frame. Range: distance from the robot centre
  // to the first LiDAR-visible obstacle pixel plus N(0, range_noise_sigma_m), floored at 0;
  // +inf when that obstacle is beyond range_max_m; NaN for a dropout. The image edge is a wall.
  // stamp_s = 0.1 s x the number of earlier scans. Every beam draws one normal and one uniform,
  // whatever its outcome, so the random stream does not depend on the geometry.
  void scan(Scan& out);
  // Drive straight ahead `distance_m` (negative: backwards). The actual distance is
  // distance_m * (1 + N(0, forward_fraction_sigma)); the heading drifts linearly along the way
  // to a total of N(0, yaw_drift_sigma_rad_per_m * sqrt(|actual| / 1 m)). The robot moves in
  // equal steps of at most 1 cm and stops at the last step where it fit (collided = true), so it
  // stops up to 1 cm short of contact. From a pose that does not fit it does not move
  // (collided = true). A non-finite distance does nothing.
  MoveResult forward(double distance_m);
  // Turn in place by `angle_rad` + N(0, pivot_sigma_rad * |angle_rad| / (pi / 2))
  // (counter-clockwise positive). A disc turning in place never collides. A non-finite angle
  // does nothing.
  void pivot(double angle_rad);

  // One continuous step of dt_s seconds of a unicycle commanded with (linear, angular):
  //  1. the command is clamped to the physics limits (a non-finite component counts as 0),
  //  2. the wheel speeds follow it with the first-order lag (exact for a constant command),
  //  3. the slip biases take one Gauss-Markov step,
  //  4. the step's distance = v dt (1 + slip + N(0, step_fraction_sigma)) and its turn =
  //     w dt (1 + slip + N(0, step_turn_fraction_sigma)) + the yaw drift of that distance,
  //  5. the robot follows the exact arc of that distance and turn, checked with fits() at least
  //     every 1 cm and 0.02 rad, so it cannot tunnel through a wall of any thickness.
  // On contact it stops at the last point that fit, still completes the step's turn (a disc
  // turning in place never collides), its linear wheel speed drops to 0 (the wheels stall) and
  // collided is set. From a pose that does not fit it only turns (collided when it was asked to
  // move). Every step draws five normals from the physics stream, whatever happens, so that
  // stream does not depend on the geometry. dt_s is clamped to 10 s; a non-finite or
  // non-positive dt_s does nothing.
  MoveResult drive(double linear_mps, double angular_radps, double dt_s);
  const WheelSpeeds& wheel_speeds() const;
  // The continuous path's generator (seeded from the seed, separate from rng()): for anything
  // that must be deterministic per seed beside drive(), e.g. the odometry noise's seed.
  std::mt19937_64& physics_rng();

  // A pose drawn uniformly from the region where the robot fits, with a uniform yaw in
  // [-pi, pi). Uses only `rng` (pass rng() to keep a single stream). Throws std::runtime_error
  // if a million draws all miss, which needs a world whose room is a sliver of no area.
  Pose2 sample_free_pose(std::mt19937_64& rng) const;
  // World centres of the pixels inside the world box [min_m, max_m] (inclusive) where the robot
  // fits, in image row-major order. For "is there room in this region" and for drawing goals.
  std::vector<Eigen::Vector2d> fitting_points_in(const Eigen::Vector2d& min_m,
                                                 const Eigen::Vector2d& max_m) const;

  // What stands at a world point, for sensors other than the LiDAR (hal/sim/depth_camera_sim.hpp):
  // nothing, an obstacle the LiDAR sees (a wall: full height), or one it does not (a hidden blob,
  // SimParams::invisible_fraction: a table top above the scan plane). Outside the image: kVisible.
  enum class Obstacle : std::uint8_t { kNone, kVisible, kHidden };
  Obstacle obstacle_at(double x_m, double y_m) const;

  std::mt19937_64& rng();
  const WorldMap& world() const;
  const SimParams& params() const;

 private:
  // What a pixel of the padded grid is to the robot and to the LiDAR.
  enum class Space : std::uint8_t { kFree = 0, kHidden = 1, kSolid = 2 };

  std::size_t padded_index(int col, int row) const;  // image (col, row); -1 and width are padding
  void build_grid();
  void hide_small_obstacles();
  void build_clearance();
  void check_room() const;
  bool fits_px(const Eigen::Vector2d& col_row_px) const;
  bool fits_exact_px(const Eigen::Vector2d& col_row_px) const;
  double cast_px(const Eigen::Vector2d& start_px, const Eigen::Vector2d& dir, double max_px) const;
  void update_wheels(double linear_mps, double angular_radps, double dt_s);
  void update_slip(double dt_s);

  WorldMap world_;
  SimParams params_;
  double radius_px_ = 0.0;
  int padded_width_ = 0;                // image width + 2: a ring of solid pixels round the image
  std::vector<Space> grid_;             // padded, row-major
  std::vector<float> clearance_px_;     // padded, distance from pixel centre to obstacle edge
  std::vector<std::uint32_t> candidates_;  // padded indices where some point may fit
  std::vector<double> beam_cos_;        // beam directions in the robot frame
  std::vector<double> beam_sin_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  Pose2 pose_;
  std::uint64_t scans_taken_ = 0;
  // The continuous path: its own generator and normal (a normal_distribution caches its second
  // draw, so sharing normal_ would leak one stream into the other).
  std::mt19937_64 physics_rng_;
  std::normal_distribution<double> physics_normal_{0.0, 1.0};
  WheelSpeeds wheels_;
  double linear_slip_ = 0.0;   // the slow scale biases of drive()
  double angular_slip_ = 0.0;
};

}  // namespace cmn
