#pragma once
// A coarse map made from a ground-truth world map by area downscaling at a chosen cell size, with
// the registration that says exactly where it lies on the world.

#include <string>

#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"

namespace cmn {

struct DeriveParams {
  double cell_size_m = 0.4;  // side of a coarse cell in world metres, > 0
  // A cell is occupied when at least this fraction of its area is occupied (unknown counts as
  // occupied: outside the mapped building), in (0, 1]. Thin walls cover a small part of a cell, so
  // this is low: a 1-px wall inside one cell of k x k pixels covers 1/k of it (0.125 at k = 8).
  // With a non-integer k a wall can straddle two cells and cover only 0.5/k of each, so a wall is
  // guaranteed to survive only when occupied_fraction <= 0.5/k.
  double occupied_fraction = 0.1;
  bool crop_to_known = true;     // drop rows / cols that are entirely unknown (keeping one margin)
  // Recorded as metadata.source: normally the world YAML's file name, which WorldMap does not
  // carry. Empty: the world image's file name is recorded instead.
  std::string world_name{};
};

struct DerivedMap {
  CoarseMap map;
  Eigen::Matrix<double, 2, 3> affine;  // world (x, y) -> (col, row), as in Registration
};

// Exact area averaging: with k = cell_size_m / resolution_m pixels per cell (any positive real;
// within 1e-9 of an integer it is taken as that integer), cell (r, c) of the full grid covers the
// image box [c*k, (c+1)*k) x [r*k, (r+1)*k), each pixel weighted by the fraction of it inside.
// Free pixels count 0, occupied and unknown 1, and the part of a cell beyond the image 1; a cell
// is occupied when its mean >= occupied_fraction, else free (the result has no unknown cell).
// The full grid is ceil(W/k) x ceil(H/k); crop_to_known then keeps only the cells that overlap a
// known pixel's row / column span, plus one cell each side. The affine is exact for the world's
// geometry (origin = lower-left corner of the image, origin yaw honoured) and the crop.
// Metadata: nominal_cell_size_m = cell_size_m, source (see world_name), processing =
// "derive cell_size_m=... occupied_fraction=... crop_to_known=0|1".
// Throws std::invalid_argument for bad params or world, a result over CoarseMap::kMaxSideCells a
// side, or a result with no free cell.
DerivedMap derive_coarse_map(const WorldMap& world, const DeriveParams& params);

}  // namespace cmn
