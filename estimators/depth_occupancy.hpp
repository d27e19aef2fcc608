#pragma once
// A depth image to a partial local occupancy (issue 13; seed §3.2.2 done on the image itself,
// with no point cloud in between). The grid is the local occupancy of docs/DESIGN.md §5 (robot at
// the centre facing east, 1 = free, 0 = occupied) with a third value, kOccupancyUnknown, for what
// the camera did not see: behind it, beside its field of view, and where its depth is 0 (no data)
// or out of its trusted range. Unknown is not free.
//
// Each valid pixel is back-projected through the intrinsics and the mount (estimators/
// depth_camera.hpp) to a point in the robot frame. Its ray from the camera is binned by azimuth
// (a table per pixel, computed once: the ray's direction does not depend on the depth). A point
// whose height lies in the obstacle band [min_height_m, max_height_m] is an obstacle: its ray is
// free up to it, and the nearest obstacle of its azimuth marks the grid from there outward, as
// the LiDAR path does (scan_occupancy.hpp: what lies behind a wall is wall to CMN). A point below
// the band is floor: nothing the band holds stood in the way, so its ray is free up to it. A point
// above the band (a ceiling, a lamp) frees its ray up to where the ray left the band.
//
// Threads: none; one owner calls build(). build() allocates nothing.

#include <array>
#include <cstdint>
#include <span>
#include <span>
#include <vector>

#include "estimators/depth_camera.hpp"
#include "estimators/local_occupancy.hpp"
#include "estimators/scan.hpp"

namespace cmn {

struct DepthOccupancyParams {
  DepthIntrinsics intrinsics;    // of the depth stream at the image's size
  MountPose mount;               // the camera on the robot; its height must lie in the band
  double depth_units_m = 0.001;  // metres per Z16 count (D4xx 0.001)
  int decimation = 1;            // use every Nth pixel in both axes (1..16)
  // The depths trusted: the D435's MinZ at 848 x 480 is about 0.17 m, and its RMS error is 34 mm
  // at 3 m (RMS = Z^2 * 0.08 / (f * B), the D4xx tuning guide), past which a table edge blurs.
  double min_depth_m = 0.17;
  double max_depth_m = 3.0;
  // The obstacle band over the floor: lower is floor (the D435's noise at 3 m and a degree of
  // pitch error put the floor up to about 5 cm off), higher passes over the robot.
  double min_height_m = 0.08;
  double max_height_m = 1.2;
  // Azimuth bins of the rays drawn: 0.006 rad (0.34 degrees) is under a pixel apart 1.4 grid
  // half-sides out on the default 128 px grid, so neighbouring rays leave no gap there.
  double bin_rad = 0.006;

  // Throws std::invalid_argument naming the first bad field and why.
  void validate() const;
};

// One depth frame reduced to what a grid needs (DepthOccupancy::extract): per azimuth bin that saw
// anything, how far its ray is free and where its nearest obstacle lies, in horizontal metres from
// the camera. A grid at any resolution or scale is drawn from it (draw_depth_views): the scale bank
// draws one per scale hypothesis, the pivot panorama four views into one frame.
struct DepthRays {
  double origin_x_m = 0.0, origin_y_m = 0.0;  // the camera, robot frame
  double bin_rad = 0.006;
  std::vector<std::int32_t> bin;  // bin b's azimuth (robot frame) is -pi + (b + 0.5) bin_rad
  std::vector<float> free_m;      // free from the camera out to this (0: nothing seen free)
  std::vector<float> obstacle_m;  // the nearest obstacle (inf: none)
};

// A view placed in a measurement's frame: the robot was turned yaw_rad (counter-clockwise) from
// that frame's heading when it took the view, about its centre (the pivot's axis).
struct PlacedDepthView {
  const DepthRays* rays = nullptr;
  double yaw_rad = 0.0;
};

// Draws the views into `out` (its size and resolution kept): with `clear`, every pixel starts
// unknown; then every view's free rays set what is still unknown free, then every view's
// obstacles mark their ray from the hit outward occupied (the thesis's element-wise minimum of
// free: occupied wins, free beats unknown). Without `clear` the views vote onto what `out`
// holds, a LiDAR grid say (estimators/occupancy_fusion.hpp's rule). `stretch` scales the robot's
// left axis before drawing (the forward axis's metres per cell over the side axis's: 1 on square
// cells). Throws std::invalid_argument for a null view, a non-finite yaw or a stretch <= 0.
// Allocates nothing.
void draw_depth_views(std::span<const PlacedDepthView> views, double stretch, bool clear, LocalOccupancy& out);

// Appends the view's obstacles to `scan` as returns from the robot's centre (angle, range) in the
// view's placed frame (PlacedDepthView), so that what reads a scan (the reactive obstacle stop)
// sees what the camera saw; the scan's range_min_m / range_max_m are widened to hold them.
// Returns the number appended.
int append_depth_obstacles(const PlacedDepthView& view, Scan& scan);

struct DepthOccupancyStats {
  int valid_pixels = 0;     // depth within [min_depth_m, max_depth_m]
  int obstacle_pixels = 0;  // of those, inside the height band
  int floor_pixels = 0;     // below it
  int above_pixels = 0;     // above it
  int rays = 0;             // azimuth bins that drew something
};

class DepthOccupancy {
 public:
  // Precomputes the per-pixel tables for images of width_px x height_px (allocates). Throws
  // std::invalid_argument on bad params (DepthOccupancyParams::validate) or a non-positive size.
  DepthOccupancy(const DepthOccupancyParams& params, int width_px, int height_px);

  // The frame's rays into `out` (cleared first; allocation-free once `out` has held a frame of
  // this camera: keep one DepthRays per view and reuse it). Throws std::invalid_argument when the image's size differs from the
  // constructor's or its stride is short of 2 * width.
  DepthOccupancyStats extract(const Z16View& image, DepthRays& out);
  // extract, then the rays drawn into `out` alone (keeps its size and resolution): every pixel is
  // overwritten. Allocates nothing.
  DepthOccupancyStats build(const Z16View& image, LocalOccupancy& out);

  const DepthOccupancyParams& params() const { return params_; }
  int width_px() const { return width_; }
  int height_px() const { return height_; }

 private:
  DepthOccupancyParams params_;
  int width_ = 0, height_ = 0;
  int bins_ = 0;
  double cam_x_m_ = 0.0, cam_y_m_ = 0.0;
  // Per decimated pixel: its azimuth bin (-1: a ray with no horizontal direction), and per metre
  // of depth the ray's horizontal distance from the camera and its change of height.
  std::vector<std::int32_t> bin_;
  std::vector<float> k_range_, k_height_;
  std::vector<float> nearest_m_, free_m_;  // per bin: nearest obstacle (inf: none), free extent
  DepthRays rays_;                         // build()'s
};

// The thesis's method (seed §3.2.2), the reference the image path is tested and measured
// against: a point cloud in the camera's optical frame (x right, y down, z forward), the camera
// at the grid's centre facing east. The grid starts free; each point with 0.01 m <= z and |x|,
// z within the grid's half side is flattened (row = centre + x / res, col = centre + z / res),
// and its pixel and those behind it along its ray, out to the grid's half diagonal, are marked
// occupied. No height band, no unknown: every point counts, floor and ceiling included.
void thesis_cloud_to_local_occupancy(std::span<const std::array<float, 3>> optical_points, LocalOccupancy& out);

}  // namespace cmn
