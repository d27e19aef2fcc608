#pragma once
// Ground-truth "world" maps in the ROS map_server format (YAML + PGM/PNG), the thesis's own map
// YAML, and export of a coarse map as ROS YAML + PGM.
//
// ROS semantics (map_server / nav2_map_server): the image is read as grey (colour averaged);
// p = (255 - v) / 255, or v / 255 with negate; mode trinary: p > occupied_thresh occupied,
// p < free_thresh free, else unknown; mode scale: like trinary, but the in-between is kept as a
// value (here: unknown, the classification the planner needs); mode raw: v itself is the ROS
// occupancy value (0 free, 100 occupied, other unknown). Alpha: fully transparent is unknown in
// trinary/scale (as map_server does). `origin` is the pose of the lower-left pixel; image row 0 is
// the top.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

enum class RosMapMode { kTrinary, kScale, kRaw };

struct RosMapYaml {
  std::filesystem::path image;   // resolved against the YAML's folder
  double resolution_m = 0.0;     // metres per pixel, > 0
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // x_m, y_m, yaw_rad of the lower-left pixel
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  RosMapMode mode = RosMapMode::kTrinary;
  bool thesis_format = false;    // read from the thesis's YAML (resolution + occ_thresh_min)
};

// A world map: one Cell per image pixel, row 0 at the top of the image.
struct WorldMap {
  RosMapYaml meta;
  int width = 0;   // pixels (image columns)
  int height = 0;  // pixels (image rows)
  std::vector<Cell> cells;

  Cell at(int row, int col) const {
    return cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
                 static_cast<std::size_t>(col)];
  }
  double fraction(Cell v) const;
  // Image (col, row) as continuous pixel coordinates of a world point (x, y) in metres, and back.
  // Pixel (c, r) covers [c, c+1) x [r, r+1); origin yaw is honoured.
  Eigen::Vector2d pixel_of(const Eigen::Vector2d& xy_m) const;
  Eigen::Vector2d world_of(const Eigen::Vector2d& col_row_px) const;
};

// Parses the YAML only (no image). Accepts the ROS map_server format and the thesis's format
// (`resolution`, `occ_thresh_min`, image = same stem as the YAML). Throws MapIoError.
RosMapYaml read_ros_map_yaml(const std::filesystem::path& yaml_path);

// Loads YAML and image. Throws MapIoError naming the YAML or the image and the reason.
WorldMap load_world_map(const std::filesystem::path& yaml_path);

// Writes `map` as YAML + PGM (map_saver values: 0 occupied, 254 free, 205 unknown), trinary,
// 0.65 / 0.196. The PGM is written beside the YAML with the same stem. `resolution_m` is the
// metres per cell to record (the map's nominal cell size if it has one, else 1.0 by convention).
// Nothing is left behind on failure. Throws MapIoError.
void save_ros_map(const CoarseMap& map, const std::filesystem::path& yaml_path,
                  double resolution_m, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());

}  // namespace cmn
