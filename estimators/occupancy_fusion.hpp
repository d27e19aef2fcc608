#pragma once
// Combining partial local occupancies (issue 13; seed §3.2.2): the four views of a pivot
// panorama into one grid, a LiDAR grid with a depth grid, and the thesis's corner fill for the
// gaps between the camera's views.
//
// Values: 1 free, 0 occupied, kOccupancyUnknown (estimators/local_occupancy.hpp) not seen. The
// rule, per pixel: occupied when any input says occupied (the thesis's element-wise minimum of
// free), else free when any says free, else unknown. A view that did not see a pixel has no vote
// there, where the thesis's grids, which start free, voted free.
//
// Threads: none. Nothing here allocates once `out` exists.

#include <span>

#include "estimators/depth_occupancy.hpp"
#include "estimators/local_occupancy.hpp"

namespace cmn {

// `out` = the rule over `views`, each rotated into out's frame: view k was taken with the robot
// turned yaw_rad[k] (counter-clockwise) from out's heading, about the grid's centre. Every view
// and `out` have the same size and resolution; pixels are sampled nearest-neighbour. Throws
// std::invalid_argument on a size mismatch, unequal spans, no view or a non-finite yaw.
void fuse_views(std::span<const LocalOccupancy* const> views, std::span<const double> yaw_rad, LocalOccupancy& out);

// `out` = the rule over two grids of one frame, size and resolution (a LiDAR grid and a depth
// grid: the LiDAR's legs and the camera's table tops both count). `out` may be either input.
void fuse_same_frame(const LocalOccupancy& a, const LocalOccupancy& b, LocalOccupancy& out);

struct CornerFillParams {
  // Side of each corner square, as a share of the grid's side (the thesis: a third).
  double corner_fraction = 1.0 / 3.0;
  // A corner more than this share occupied (of all its pixels, seen or not) is filled occupied
  // whole. The thesis's text says 20%; about half of a corner falls in the gaps of a 4-view
  // D435 panorama, so a corner whose seen half is 40% wall qualifies.
  double occupied_fraction = 0.2;

  void validate() const;  // throws std::invalid_argument naming the field
};

// The corner fill; returns how many of the four corners it filled.
int fill_corners(LocalOccupancy& grid, const CornerFillParams& params = {});

}  // namespace cmn
