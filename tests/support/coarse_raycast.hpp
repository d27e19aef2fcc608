#pragma once
// A LiDAR scan taken on a coarse map itself, for the particle filter's tests and benchmarks: the
// robot at (x, y) cells (x along columns, y down the rows), yaw counter-clockwise from east, the
// map at `m_per_cell`. Each beam marches in steps of 1/50 cell until it leaves free space.
// Deliberately naive (it is the reference the filter is checked against, not a fast path).

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "estimators/coarse_map.hpp"
#include "estimators/scan.hpp"

namespace cmn::testing {

inline Scan raycast_scan(const CoarseMap& map, double x_cells, double y_cells, double yaw_rad,
                         double m_per_cell, int beams = 360, double range_max_m = 12.0,
                         double noise_m = 0.0, std::mt19937* rng = nullptr) {
  Scan scan;
  scan.range_min_m = 0.05f;
  scan.range_max_m = static_cast<float>(range_max_m);
  std::normal_distribution<double> g(0.0, 1.0);
  const double step = 0.02;
  for (int k = 0; k < beams; ++k) {
    const double a = -std::numbers::pi + 2.0 * std::numbers::pi * k / beams;
    const double dx = std::cos(yaw_rad + a), dy = -std::sin(yaw_rad + a);
    double t = 0.0;
    float range = std::numeric_limits<float>::infinity();
    while (t * m_per_cell <= range_max_m) {
      const double px = x_cells + t * dx, py = y_cells + t * dy;
      if (!map.is_free({static_cast<int>(std::floor(py)), static_cast<int>(std::floor(px))})) {
        double r = t * m_per_cell;
        if (rng != nullptr && noise_m > 0.0) r += noise_m * g(*rng);
        range = static_cast<float>(r);
        break;
      }
      t += step;
    }
    scan.angles_rad.push_back(static_cast<float>(a));
    scan.ranges_m.push_back(range);
  }
  return scan;
}

}  // namespace cmn::testing
