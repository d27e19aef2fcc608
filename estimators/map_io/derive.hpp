#pragma once
// A coarse map made from a ground-truth world map by area downscaling at a chosen cell size, with
// the registration that says exactly where it lies on the world.

#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"

namespace cmn {

struct DeriveParams {
  double cell_size_m = 0.4;
  // A cell is occupied when at least this fraction of its area is occupied (unknown counts as
  // occupied: outside the mapped building). Thin walls cover a small part of a cell, so this is low.
  double occupied_fraction = 0.1;
  bool crop_to_known = true;     // drop rows / cols that are entirely unknown (keeping one margin)
};

struct DerivedMap {
  CoarseMap map;
  Eigen::Matrix<double, 2, 3> affine;  // world (x, y) -> (col, row), as in Registration
};

// Throws std::invalid_argument for bad params or a result with no free cell / too many cells.
DerivedMap derive_coarse_map(const WorldMap& world, const DeriveParams& params);

}  // namespace cmn
