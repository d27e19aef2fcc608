#pragma once
// A seeded generator of hand-drawn-like coarse maps: a coarse map of a ground-truth world with the
// distortions a person introduces when sketching (wrong proportions, a slight turn, a wobbly
// pen, furniture left out, walls drawn thick or thin, a few wrong cells), plus the registration
// (docs/DESIGN.md §6.2) that says exactly where every world point falls on it, so that the
// simulator can judge success in the world. docs/sketches.md describes each distortion.

#include <array>
#include <cstdint>
#include <string>

#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"

namespace cmn {

struct SketchParams {
  std::uint64_t seed = 1;      // drives every random draw (std::mt19937_64, one stream per distortion)
  double cell_size_m = 0.4;    // undistorted true metres per cell, > 0
  double occupied_fraction = 0.1;  // as DeriveParams: occupied from this fraction of a cell, (0, 1]
  bool crop_to_known = true;   // as DeriveParams: keep the known area plus one cell each side

  // Stretch along the sketch's columns (x) and rows (y): s = 0.2 draws distances along that axis
  // 20% too long, i.e. (1 + s) / cell_size_m cells per metre, cell_size_m / (1 + s) metres per
  // cell. Each in [-0.5, 0.5]. random_stretch in [0, 0.25] adds a value drawn uniformly in
  // [-random_stretch, random_stretch] to each axis.
  double stretch_x = 0.0;
  double stretch_y = 0.0;
  double random_stretch = 0.0;
  // The sketch is turned by this angle: world features appear rotated counter-clockwise on the map
  // as displayed (row 0 at the top). In [-3, 3]; random_rotation_deg in [0, 3] adds a value drawn
  // uniformly in [-random_rotation_deg, random_rotation_deg].
  double rotation_deg = 0.0;
  double random_rotation_deg = 0.0;
  // A smooth displacement in cells added after the affine, each axis a sum of 3 plane waves of
  // random direction and phase with wavelengths in [2, 4] * warp_length_m, scaled so that it never
  // exceeds warp_cells. warp_cells in [0, 2]; warp_length_m > 0. Written as the registration's
  // warp grid (nodes every warp_length_m / 4) and the map is rendered through that same grid.
  double warp_cells = 0.0;
  double warp_length_m = 3.0;
  // Furniture left out: every 8-connected component of occupied world pixels other than the
  // largest (the building's walls) that is at most furniture_max_m2 in area and touches no unknown
  // pixel is made free with probability drop_furniture, in [0, 1].
  double drop_furniture = 0.0;
  double furniture_max_m2 = 1.0;
  // Walls drawn thick or thin, per pen stroke (a 4-connected component of occupied cells of the
  // rendered map): with probability thick_walls the stroke grows by one cell on one drawn side
  // vertically and one horizontally; else with probability thin_walls it loses its layer on one
  // drawn side wherever the wall is at least 2 cells thick there. thick_walls + thin_walls <= 1.
  double thick_walls = 0.0;
  double thin_walls = 0.0;
  // This many distinct cells off the map's border flipped (free <-> occupied); the last free cell
  // is never flipped.
  int wrong_cells = 0;

  // Record cell_size_m as the map's nominal cell size (normally left empty: a sketch has no known
  // scale).
  bool record_nominal_cell_size = false;
  // Recorded as metadata.source; empty: the world image's file name.
  std::string world_name{};
};

// What the seed drew, for reports and tests.
struct SketchDraws {
  double stretch_x = 0.0, stretch_y = 0.0, rotation_deg = 0.0;  // the totals applied
  int furniture_dropped = 0;  // world components made free
  int strokes_thickened = 0, strokes_thinned = 0;
  int cells_flipped = 0;
};

struct Sketch {
  CoarseMap map;
  Eigen::Matrix<double, 2, 3> affine;  // world (x, y) -> (col, row), as in Registration
  RegistrationWarp warp;               // empty when warp_cells == 0
  SketchDraws draws;
};

// Renders the sketch: each cell is sampled on an n x n grid of points (spacing at most half a world
// pixel), each point taken back to the world through the inverse of affine + warp (fixed-point
// iterations), and counted as occupied when the world pixel there is occupied or unknown (or
// outside the image). Without stretch, rotation or warp the geometry is derive_coarse_map's, with
// its exact area averaging. Furniture is dropped from the world before rendering; thick / thin
// walls and wrong cells are applied to the rendered map, in that order.
// Same world, params and seed give an identical result.
// Throws std::invalid_argument for params out of range, a warp too strong to be inverted (it
// would fold the map), a result over CoarseMap::kMaxSideCells a side or with no free cell.
Sketch make_sketch(const WorldMap& world, const SketchParams& params);

// The registration of a sketch: its affine and warp (world and coarse paths left empty).
Registration sketch_registration(const Sketch& sketch);

// True metres per cell step along the map's columns (x) and rows (y): the norms of the columns of
// the inverse of the affine's linear part (the warp ignored).
std::array<double, 2> metres_per_cell(const Registration& reg);

// The "key=value ..." line recorded as the map's metadata.processing.
std::string sketch_processing_line(const SketchParams& params, const SketchDraws& draws);

}  // namespace cmn
