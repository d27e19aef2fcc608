#pragma once
// The simulated world of cmn-sim (usable without threads): a ROS map (unknown = occupied), a
// disc robot, a 360-beam LiDAR by ray casting, noisy discrete actions, collisions that stop the
// robot. Deterministic per seed: every random draw comes from the simulator's own generator.
// The next issue drives it with the real controllers through a twist interface; the discrete
// actions here are the seam they replace.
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

struct SimParams {
  double robot_radius_m = 0.18;  // > 0
  LidarParams lidar;
  ActionNoiseParams noise;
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

  // A pose drawn uniformly from the region where the robot fits, with a uniform yaw in
  // [-pi, pi). Uses only `rng` (pass rng() to keep a single stream). Throws std::runtime_error
  // if a million draws all miss, which needs a world whose room is a sliver of no area.
  Pose2 sample_free_pose(std::mt19937_64& rng) const;
  // World centres of the pixels inside the world box [min_m, max_m] (inclusive) where the robot
  // fits, in image row-major order. For "is there room in this region" and for drawing goals.
  std::vector<Eigen::Vector2d> fitting_points_in(const Eigen::Vector2d& min_m,
                                                 const Eigen::Vector2d& max_m) const;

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
};

}  // namespace cmn
