#pragma once
// Ground-truth "world" maps in the ROS map_server format (YAML + PGM/PNG), the thesis's own map
// YAML, and export of a coarse map as ROS YAML + PGM.
//
// ROS semantics (map_server / nav2_map_server): the image is read as grey (the mean of the colour
// channels, as map_server does; 16-bit images are scaled to 0..255); p = (255 - v) / 255, or v / 255
// with negate. Mode trinary: p > occupied_thresh occupied, p < free_thresh free, else unknown; with
// the usual 0.65 / 0.196, v <= 89 is occupied, v >= 206 free and 90..205 unknown (205 is unknown only
// because p = 0.19608 > 0.196). Mode scale: like trinary, but ROS keeps the in-between as a value; here
// it is unknown, the classification the planner needs. Mode raw (as nav2): v itself is the ROS
// occupancy percentage and negate does not apply; v / 100 is classified with the same thresholds, so
// 0 is free, 100 occupied and anything above 100 unknown. Alpha: a fully transparent pixel is unknown
// in every mode. `origin` is the world pose of the lower-left corner of the image; image row 0 is the
// top.
//
// Keys: image, resolution, origin, negate (0 / 1 or true / false), occupied_thresh and free_thresh are
// required, as map_server requires them; mode is optional (default trinary); other keys are ignored,
// as map_server ignores them.

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "estimators/coarse_map.hpp"
#include "estimators/map_io/image.hpp"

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
// (`resolution`, `occ_thresh_min`, optional `occ_thresh_max`, no `image`): its image is the file with
// the YAML's stem beside it (.png, .PNG, .jpg, .JPG, .jpeg, .pgm, first found); a pixel brighter
// than occ_thresh_min is free and every other opaque pixel occupied (transparent is unknown, as
// above). It is recorded as negate 0, trinary, free_thresh = occupied_thresh =
// (255 - occ_thresh_min) / 255, origin 0 and thesis_format set.
// An absolute `image` that does not exist is replaced by the file of the same name beside the YAML if
// there is one: maps are routinely copied off the machine that saved them (tb3_office), and this is
// the edit users make by hand. Input over 1 MiB is refused before parsing.
// Throws MapIoError naming the YAML, the key and the reason.
RosMapYaml read_ros_map_yaml(const std::filesystem::path& yaml_path);

// Loads YAML and image (PNG or PGM / PPM, read_image of image.hpp; 8- or 16-bit; grey, grey +
// alpha, RGB or RGBA). Throws MapIoError naming the YAML or the image and the reason (missing,
// unreadable, truncated or corrupt image, a side of 0 or over kMaxWorldImageSidePx, or a format
// cmnd does not read, such as the JPEG photo beside a thesis-format YAML: cmn-map imports those).
WorldMap load_world_map(const std::filesystem::path& yaml_path);

// World (x, y) metres to continuous image (col_px, row_px) as an affine map: the origin is the
// lower-left corner of the image, the image's +col axis points along the origin yaw and row 0 is
// the top (WorldMap::pixel_of for one point). derive_coarse_map and make_sketch build on it.
Eigen::Matrix<double, 2, 3> world_to_pixel(const WorldMap& world);

// The same bound as read_image (image.hpp), which decodes every map image.
inline constexpr int kMaxWorldImageSidePx = kMaxImageSidePx;

// Classifies each pixel of a decoded map image with `classify(grey, transparent)`, where grey is
// the mean of the colour channels in 0..255 (16-bit samples scaled) and transparent means
// alpha == 0. Row-major, row 0 at the top. Throws MapIoError naming `image_path` (a side of 0 or
// over max_side_px; `too_large_hint` is appended to the too-large message).
struct ClassifiedImage {
  int width = 0;
  int height = 0;
  std::vector<Cell> cells;
};
ClassifiedImage classify_image(const Image& image, const std::filesystem::path& image_path,
                               const std::function<Cell(double grey, bool transparent)>& classify,
                               int max_side_px = kMaxWorldImageSidePx,
                               const std::string& too_large_hint = {});

// Reads the image with read_image (image.hpp), then classify_image. `referenced_by` (may be
// empty) names the file that pointed at the image, for the error message. Throws MapIoError naming
// the image (missing, unreadable, truncated, corrupt, or as classify_image).
ClassifiedImage read_classified_image(const std::filesystem::path& image_path,
                                      const std::function<Cell(double grey, bool transparent)>& classify,
                                      int max_side_px = kMaxWorldImageSidePx,
                                      const std::string& too_large_hint = {},
                                      const std::filesystem::path& referenced_by = {});

// Throws MapIoError unless `target` could be written: its folder exists and it is not a directory.
void check_output_path(const std::filesystem::path& target);

// Writes `map` as YAML + PGM (map_saver values: 0 occupied, 254 free, 205 unknown), trinary,
// 0.65 / 0.196. The PGM is written beside the YAML with the same stem. `resolution_m` is the
// metres per cell to record (the map's nominal cell size if it has one, else 1.0 by convention).
// The image key is the PGM's file name (relative). The PGM is written first, then the YAML, each
// atomically; if the YAML fails the PGM is removed again (a PGM that existed before is then gone too).
// Throws MapIoError (missing folder, a target that is a directory, bad resolution / origin, I/O).
void save_ros_map(const CoarseMap& map, const std::filesystem::path& yaml_path,
                  double resolution_m, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());

}  // namespace cmn
