#pragma once
// The reactive obstacle stop (seed §3.2.1, "wall ahead"): forward motion is forbidden while the
// region just ahead of the robot in the scan's local occupancy is more than occupied_fraction
// occupied, while the latest scan is older than max_scan_age_s, and before the first scan (fail
// closed). Turning in place stays allowed.
//
// The region is the one estimators' front_occupied_fraction() counts (for `cells` = 3 the
// front-centre ninth of the grid: the middle third of its east side), and the occupancy is the
// one scan_to_local_occupancy() draws with ScanOccupancyParams{ray_width_px} (not conical rays):
// each valid return marks the Bresenham line from its hit to the grid's edge. Here only the
// region is rasterised, into a bitmap sized once at construction, and only the part of each ray
// that can reach the region is stepped (rays that cannot are culled), never the whole 128x128
// grid. tests/rt/obstacle_stop_test.cpp compares the two on random and structured scans.
//
// Threads: construct on any thread; rt_check() and rt_front_occupied_fraction() on the control
// thread only (they reuse the bitmap): no allocation, locking or I/O.

#include <cstdint>
#include <vector>

#include "estimators/local_occupancy.hpp"
#include "hal/types.hpp"

namespace cmn::rt {

struct ObstacleStopParams {
  LocalOccupancyParams grid;       // the local occupancy the region is part of (128 px, 0.01 m/px)
  int cells = 3;                   // the grid spans cells x cells cells (odd, 3..size_px)
  int ray_width_px = 1;            // as ScanOccupancyParams::ray_width_px (>= 1)
  double occupied_fraction = 0.25; // forbid forward when the region is more occupied, (0, 1)
  double max_scan_age_s = 0.5;     // an older scan forbids forward, > 0

  // Throws std::invalid_argument("obstacle stop params: FIELD = VALUE: REASON").
  void validate() const;
};

enum class ForwardVerdict : std::uint8_t {
  kClear,      // forward allowed
  kObstacle,   // the front region is over the threshold
  kScanStale,  // the latest scan is too old (or stamped in the future by more than the age)
  kNoScan,     // no scan yet
};

struct ObstacleCheck {
  ForwardVerdict verdict = ForwardVerdict::kNoScan;
  double occupied_fraction = 0.0;  // of the front region, for the last fresh scan (0 otherwise)
  bool forward_allowed() const { return verdict == ForwardVerdict::kClear; }
};

// The front region in grid pixels: rows [row_begin, row_end), cols [col_begin, col_end).
struct PixelBox {
  int row_begin = 0, row_end = 0, col_begin = 0, col_end = 0;
  int rows() const { return row_end - row_begin; }
  int cols() const { return col_end - col_begin; }
};

class ObstacleStop {
 public:
  // Validates (throws std::invalid_argument) and sizes the region bitmap.
  explicit ObstacleStop(const ObstacleStopParams& params);

  // The verdict for the latest scan (nullptr or stamp 0: none) at now_ns.
  ObstacleCheck rt_check(hal::TimeNs now_ns, const hal::ScanSample* scan);

  // Occupied fraction of the front region in the local occupancy of `scan` (ignores its age).
  double rt_front_occupied_fraction(const hal::ScanSample& scan);

  const ObstacleStopParams& params() const { return params_; }
  const PixelBox& region() const { return region_; }

 private:
  struct PixelRay;
  void rt_mark_ray(const PixelRay& ray);
  void rt_mark_line(PixelRay ray, int minor_offset_px);
  void rt_mark(bool col_major, int major, int minor);
  bool reaches_region(const PixelRay& ray) const;

  ObstacleStopParams params_;
  PixelBox region_;
  std::vector<std::uint8_t> marked_;  // region_.rows() x region_.cols(), row-major
  int marked_count_ = 0;
};

}  // namespace cmn::rt
