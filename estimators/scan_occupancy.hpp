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
  // Rays drawn this many pixels wide (odd, >= 1; an even value is drawn as the next odd one,
  // < 1 as 1), so far pixels between neighbouring rays leave no free speckle. The width is
  // counted along the ray's minor axis (rows for a mostly horizontal ray), which keeps the
  // offset lines touching; across the ray it is between width / sqrt(2) and width.
  int ray_width_px = 1;
  // Widen rays with distance instead: each ray covers the angular sector half-way to each of its
  // neighbours in scan order (at most 5 degrees either side, so a scan gap or unsorted angles
  // cannot paint a huge wedge), filled from its hit distance outward. Overrides ray_width_px.
  bool conical_rays = false;
};

// Overwrites every pixel of `out` (keeps its size and resolution). A valid return (finite, > 0,
// within [range_min_m, range_max_m]) whose hit pixel lies inside the grid marks its Bresenham
// line from the hit to the grid edge occupied (0); every other pixel is free (1). Returns the
// number of rays drawn (returns beyond the grid's reach, ~half its diagonal, are not counted).
// Beams beyond min(angles_rad.size(), ranges_m.size()) are ignored. Allocation-free: safe on a
// hot path once `out` exists.
int scan_to_local_occupancy(const Scan& scan, const ScanOccupancyParams& params, LocalOccupancy& out);

// Fraction of occupied (< 0.5) pixels in the block of the cell just ahead, for a grid that spans
// `cells` x `cells` cells (odd, >= 3): with t = size / cells and h = cells / 2 (rounded down),
// rows [h t, size - h t) and cols [size - h t, size - (h - 1) t). For 3 cells that is the
// front-centre ninth; for 128 px at 0.01 m/px, 0.22 .. 0.64 m ahead and 0.22 m either side.
// Throws std::invalid_argument for an even or smaller `cells`.
double front_occupied_fraction(const LocalOccupancy& grid, int cells = 3);

// "A wall is ahead": the cell ahead more than `occupied_fraction` occupied (thesis 0.25, with the
// grid spanning 3 cells: the front-centre ninth).
inline bool wall_ahead(const LocalOccupancy& grid, double occupied_fraction = 0.25, int cells = 3) {
  return front_occupied_fraction(grid, cells) > occupied_fraction;
}

}  // namespace cmn
