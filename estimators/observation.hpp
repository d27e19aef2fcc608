#pragma once
// What one CMN step measured, for the discrete filter (issue 13's perception modes): the LiDAR's
// scan, the depth panorama's views, or both, and how that becomes a local occupancy at a given
// scale. The scale bank draws one grid per scale hypothesis from it; the navigator draws one at
// its estimate for the wall-ahead test.
//
// The grid: the LiDAR's (scan_occupancy.hpp: all free but its walls), then the depth views voting
// over it (depth_occupancy.hpp draw_depth_views: occupied wins, free beats unknown), or over
// unknown when there is no scan. Depth alone then gets the thesis's corner fill (occupancy_fusion.
// hpp) for the gaps between its views; with the LiDAR there is no gap to fill. A ready grid (an
// RGB network's, estimators/rgb/) is resampled to the scale drawn and votes last, as a view does.
//
// Threads: none. draw() allocates nothing once it has drawn a scan of that many beams.

#include <cstdint>
#include <span>

#include "estimators/depth_occupancy.hpp"
#include "estimators/local_occupancy.hpp"
#include "estimators/occupancy_fusion.hpp"
#include "estimators/scan.hpp"
#include "estimators/scan_occupancy.hpp"

namespace cmn {

// What the filter measures with: the LiDAR's scan, the depth panorama, both fused, or the grid an
// RGB network predicts from a colour panorama.
enum class Perception : std::uint8_t { kLidar, kDepth, kFused, kRgb };
const char* perception_name(Perception p);  // "lidar", "depth", "fused", "rgb"

struct Observation {
  const Scan* scan = nullptr;               // the LiDAR's (nullptr: not part of this measurement)
  std::span<const PlacedDepthView> depth;   // the depth views (empty: none)
  // A local occupancy measured in metres (robot at its centre facing +col; 1 = free, unknown as
  // kOccupancyUnknown), e.g. an RGB network's 1.28 m grid; nullptr: none.
  const LocalOccupancy* grid = nullptr;

  bool empty() const { return scan == nullptr && depth.empty() && grid == nullptr; }
};

struct ObservationDrawParams {
  ScanOccupancyParams rays;
  bool fill_corners = true;  // depth without a scan: the corner fill
  CornerFillParams corners;
};

class ObservationDrawer {
 public:
  // Throws std::invalid_argument on bad corner-fill params.
  explicit ObservationDrawer(const ObservationDrawParams& params = {});

  // Overwrites `out` (size and resolution kept) with `obs` drawn with its side axis stretched by
  // `stretch` (the forward axis's metres per cell over the side axis's; 1 on square cells). An
  // empty observation draws all unknown. Throws std::invalid_argument for a stretch <= 0 or a
  // bad view (draw_depth_views).
  void draw(const Observation& obs, double stretch, LocalOccupancy& out);

  const ObservationDrawParams& params() const { return params_; }

 private:
  ObservationDrawParams params_;
  Scan scaled_scan_;  // the scan with its side axis stretched
};

// Draws `grid` into `out` at out's resolution with the side axis stretched by `stretch`
// (nearest pixel; what falls outside `grid` says nothing). With `clear` every pixel of `out`
// starts unknown; otherwise the grid votes over what `out` holds: occupied (< 0.5) wins, free
// fills what is unknown. Throws std::invalid_argument for a stretch <= 0.
void draw_metric_grid(const LocalOccupancy& grid, double stretch, bool clear, LocalOccupancy& out);

}  // namespace cmn
