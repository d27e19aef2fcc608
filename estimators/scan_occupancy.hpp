#pragma once
// Local occupancy from a 2D scan (seed §3.2.1, with its sign slip fixed): the grid starts free,
// and each valid return marks the pixels from the hit out to the grid's edge along its ray as
// occupied (what lies behind a wall is unknown, and CMN's map calls it wall). Robot at the grid
// centre facing east (+col); a point (x forward, y left) lands at col = c0 + x / m_per_px,
// row = r0 - y / m_per_px, (r0, c0) = (size/2, size/2) (LocalOccupancy::pixel_of).

#include "estimators/local_occupancy.hpp"
#include "estimators/scan.hpp"

namespace cmn {

struct ScanOccupancyParams {
  // Rays drawn this many pixels wide (odd, >= 1), so far pixels between neighbouring rays leave
  // no free speckle.
  int ray_width_px = 1;
  // Widen rays with distance instead: each ray covers the angular sector between it and its
  // neighbours. Overrides ray_width_px when true.
  bool conical_rays = false;
};

// Overwrites every pixel of `out` (keeps its size and resolution). Returns the number of rays
// used. Allocation-free: safe on a hot path once `out` exists.
int scan_to_local_occupancy(const Scan& scan, const ScanOccupancyParams& params, LocalOccupancy& out);

// Fraction of occupied (< 0.5) pixels in the front-centre ninth of the grid: rows in the middle
// third, cols in the east third.
double front_occupied_fraction(const LocalOccupancy& grid);

// "A wall is ahead": the front-centre ninth more than `occupied_fraction` occupied (thesis 0.25).
inline bool wall_ahead(const LocalOccupancy& grid, double occupied_fraction = 0.25) {
  return front_occupied_fraction(grid) > occupied_fraction;
}

}  // namespace cmn
