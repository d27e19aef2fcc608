#include "estimators/observation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cmn {

const char* perception_name(Perception p) {
  switch (p) {
    case Perception::kLidar: return "lidar";
    case Perception::kDepth: return "depth";
    case Perception::kFused: return "fused";
    case Perception::kRgb: return "rgb";
  }
  return "?";
}

ObservationDrawer::ObservationDrawer(const ObservationDrawParams& params) : params_(params) {
  params_.corners.validate();
}

void ObservationDrawer::draw(const Observation& obs, double stretch, LocalOccupancy& out) {
  if (!(stretch > 0.0) || !std::isfinite(stretch))
    throw std::invalid_argument("observation: the stretch must be > 0, got " + std::to_string(stretch));
  if (obs.scan != nullptr) {
    if (stretch == 1.0) {
      scan_to_local_occupancy(*obs.scan, params_.rays, out);
    } else {
      // Rays stay rays under a linear map, so the free space behind each return maps correctly.
      const Scan& scan = *obs.scan;
      const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
      scaled_scan_.angles_rad.resize(n);
      scaled_scan_.ranges_m.resize(n);
      scaled_scan_.range_min_m = 0.0f;
      scaled_scan_.range_max_m = std::numeric_limits<float>::max();
      for (std::size_t i = 0; i < n; ++i) {
        const float r = scan.ranges_m[i];
        const bool valid = std::isfinite(r) && r > 0.0f && r >= scan.range_min_m && r <= scan.range_max_m;
        const double x = r * std::cos(scan.angles_rad[i]);
        const double y = r * std::sin(scan.angles_rad[i]) * stretch;
        scaled_scan_.angles_rad[i] = static_cast<float>(std::atan2(y, x));
        scaled_scan_.ranges_m[i] = valid ? static_cast<float>(std::hypot(x, y)) : std::numeric_limits<float>::quiet_NaN();
      }
      scan_to_local_occupancy(scaled_scan_, params_.rays, out);
    }
  }
  const bool only_grid = obs.scan == nullptr && obs.depth.empty() && obs.grid != nullptr;
  if (!only_grid && (obs.scan == nullptr || !obs.depth.empty()))
    draw_depth_views(obs.depth, stretch, obs.scan == nullptr, out);
  if (obs.scan == nullptr && !obs.depth.empty() && params_.fill_corners) fill_corners(out, params_.corners);
  if (obs.grid != nullptr) draw_metric_grid(*obs.grid, stretch, only_grid, out);
}

void draw_metric_grid(const LocalOccupancy& grid, double stretch, bool clear, LocalOccupancy& out) {
  if (!(stretch > 0.0) || !std::isfinite(stretch))
    throw std::invalid_argument("metric grid: the stretch must be > 0, got " + std::to_string(stretch));
  const int n = out.size_px();
  const double half = 0.5 * n, m = out.m_per_px();
  for (int row = 0; row < n; ++row) {
    // The pixel's centre in the robot frame (x forward, y left) at out's scale, then back through
    // the stretch into metres on the grid's side axis.
    const double y = (half - (row + 0.5)) * m / stretch;
    for (int col = 0; col < n; ++col) {
      const double x = (col + 0.5 - half) * m;
      const Eigen::Vector2i px = grid.pixel_of({x, y});
      const float g = grid.in_bounds(px.x(), px.y()) ? grid.at(px.x(), px.y()) : kOccupancyUnknown;
      if (clear) {
        out.set(row, col, g);
        continue;
      }
      if (g == kOccupancyUnknown) continue;
      const float o = out.at(row, col);
      if (g < 0.5f) out.set(row, col, std::min(o == kOccupancyUnknown ? 1.0f : o, g));
      else if (o == kOccupancyUnknown) out.set(row, col, g);
    }
  }
}

}  // namespace cmn
