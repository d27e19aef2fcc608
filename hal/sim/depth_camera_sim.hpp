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
// stored is along the optical axis, in mm. A level camera (no pitch or roll) marches once per
// image column instead, as all of a column's rays share one horizontal direction (the same scene
// to the edges' bisection, tests compare the two). Artefacts of the D4xx (the tuning guide's figures):
// depth nearer than MinZ = fx * B / 126 or beyond max_depth_m reads 0; with noise on, the depth
// gets N(0, (Z^2 * 0.08 / (fx * B))^2) (3.8 mm at 1 m, 15 mm at 2 m at 848 x 480); each pixel is
// lost (0) with hole_probability. The left-edge band and the occlusion shadows of a real stereo
// pair are not modelled.
//
// Threads: one owner; render() is deterministic per seed and the sequence of calls.

#include <cstdint>
#include <random>
#include <utility>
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
  // 1..8: the frame is (width / decimation) x (height / decimation), as the librealsense
  // decimation filter delivers it: every such pixel is one ray through the native intrinsics
  // scaled by 1 / decimation. MinZ and the noise stay the native stream's (its disparity search
  // and its error do not change with the filter's output size).
  int decimation = 1;

  // Throws std::invalid_argument naming the field.
  void validate() const;
  double min_depth_m() const { return intrinsics.fx_px * baseline_m / 126.0; }
};

// The camera cmn-sim's trials and cmnd's hal.sim.depth_camera use: a D435 at 848 x 480, level at
// `height_m`, decimated by 4 (212 x 120, the librealsense decimation filter: a sixteenth of the
// rays to render), rendered out to 3.5 m (past the 3 m the occupancy trusts nothing is used).
inline SimDepthCameraParams decimated_d435(double height_m = 0.6) {
  SimDepthCameraParams p;
  p.decimation = 4;
  p.max_depth_m = 3.5;
  p.mount.z_m = height_m;
  return p;
}

class SimDepthCamera {
 public:
  // `world` must outlive the camera. Throws std::invalid_argument on bad params.
  SimDepthCamera(const WorldSim& world, const SimDepthCameraParams& params, std::uint64_t seed);

  // The frame at the robot's pose `robot` (world frame), into `z16` (resized to out_width *
  // out_height * 2 bytes, little-endian, stride 2 * out_width). Returns the view of it.
  Z16View render(const Pose2& robot, std::vector<std::uint8_t>& z16);
  // The colour image of the same view (a colour stream aligned to the depth one, same size and
  // intrinsics), 8-bit RGB row-major into `rgb` (3 * out_width * out_height bytes): the floor,
  // walls, table tops and ceiling in flat colours, darker with distance. No noise. It draws
  // nothing from the random stream, so render()'s frames do not depend on it.
  void render_rgb(const Pose2& robot, std::vector<std::uint8_t>& rgb);

  const SimDepthCameraParams& params() const { return params_; }
  // The frame's size and intrinsics after decimation: what a DepthOccupancy for it needs.
  int out_width_px() const { return params_.width_px / params_.decimation; }
  int out_height_px() const { return params_.height_px / params_.decimation; }
  DepthIntrinsics out_intrinsics() const;

 private:
  // The optical depth of every pixel at `robot`, before the artefacts, into depth_.
  void scene(const Pose2& robot);
  double cast(double cx, double cy, double cz, double dx, double dy, double dz) const;
  // A level camera (no pitch, no roll) sees one horizontal direction per image column: the map is
  // marched once per column (march_column), and each pixel's depth is where its ray first meets
  // what that march found (column_depth). The same scene as cast(), a column's worth faster.
  void march_column(double cx, double cy, double dx, double dy);
  double column_depth(double cz, double horizontal, double dz) const;
  bool level() const;

  const WorldSim& world_;
  SimDepthCameraParams params_;
  std::array<double, 9> optical_to_robot_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  // march_column's result, in horizontal metres from the camera: the LiDAR-hidden stretches (table
  // tops' footprints) in order, and the first wall (inf: none within range).
  std::vector<std::pair<double, double>> hidden_;
  double wall_s_ = 0.0;
  std::vector<double> depth_;  // render()'s scene before the artefacts, row-major
};

}  // namespace cmn
