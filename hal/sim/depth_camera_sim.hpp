#pragma once
// A simulated D435-like depth camera in WorldSim's world (issue 13): the world's 2-D map given
// heights, rendered to a Z16 frame that goes into the same pipeline as the V4L2 driver's
// (estimators/depth_camera.hpp: Z16View; estimators/depth_occupancy.hpp).
//
// Heights: a pixel the LiDAR sees (walls, shelves) stands from the floor to wall_height_m, and so
// does the room's ceiling above; a hidden pixel (SimParams::invisible_fraction: what the LiDAR's
// plane passes under) is a table top between table_bottom_m and table_top_m; the floor is z = 0.
//
// Per image pixel the ray from the camera (robot pose, then the mount) is marched over the map in
// steps of half a map pixel until it hits a wall, a table top, the floor or the ceiling; the depth
// stored is along the optical axis, in mm. Artefacts of the D4xx (the tuning guide's figures):
// depth nearer than MinZ = fx * B / 126 or beyond max_depth_m reads 0; with noise on, the depth
// gets N(0, (Z^2 * 0.08 / (fx * B))^2) (3.8 mm at 1 m, 15 mm at 2 m at 848 x 480); each pixel is
// lost (0) with hole_probability. The left-edge band and the occlusion shadows of a real stereo
// pair are not modelled.
//
// Threads: one owner; render() is deterministic per seed and the sequence of calls.

#include <cstdint>
#include <random>
#include <vector>

#include "estimators/depth_camera.hpp"
#include "estimators/pose.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn {

struct SimDepthCameraParams {
  int width_px = 848;
  int height_px = 480;
  DepthIntrinsics intrinsics{424.2, 424.2, 423.4, 240.0};  // one D435 at 848 x 480
  MountPose mount{0.0, 0.0, 0.3, 0.0, 0.0, 0.0};
  double baseline_m = 0.05;    // the stereo baseline (D435: 50 mm)
  double max_depth_m = 10.0;
  double wall_height_m = 2.5;  // walls, and the ceiling's height
  double table_bottom_m = 0.70;
  double table_top_m = 0.75;
  bool noise = true;
  double hole_probability = 0.0;  // [0, 1]

  // Throws std::invalid_argument naming the field.
  void validate() const;
  double min_depth_m() const { return intrinsics.fx_px * baseline_m / 126.0; }
};

class SimDepthCamera {
 public:
  // `world` must outlive the camera. Throws std::invalid_argument on bad params.
  SimDepthCamera(const WorldSim& world, const SimDepthCameraParams& params, std::uint64_t seed);

  // The frame at the robot's pose `robot` (world frame), into `z16` (resized to width * height * 2
  // bytes, little-endian, stride 2 * width). Returns the view of it.
  Z16View render(const Pose2& robot, std::vector<std::uint8_t>& z16);

  const SimDepthCameraParams& params() const { return params_; }

 private:
  double cast(double cx, double cy, double cz, double dx, double dy, double dz) const;

  const WorldSim& world_;
  SimDepthCameraParams params_;
  std::array<double, 9> optical_to_robot_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace cmn
