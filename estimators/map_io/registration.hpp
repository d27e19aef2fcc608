#pragma once
// Registration of a coarse map on a world map (`*.reg.yaml`, docs/DESIGN.md §6.2): where each world
// point falls on the coarse map. Used for evaluation in simulation only.

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

struct RegistrationWarp {
  double x0_m = 0.0, y0_m = 0.0, step_m = 1.0;
  int cols = 0, rows = 0;
  std::vector<double> dcol, drow;  // rows*cols each, row-major
  bool empty() const { return cols == 0 || rows == 0; }
  // Bilinear offset (dcol, drow) in cells at a world point: node (i, j) sits at
  // (x0_m + j*step_m, y0_m + i*step_m); outside the grid the nearest edge value holds. Zero when
  // empty(). The caller guarantees dcol / drow hold rows*cols values (read_registration checks).
  Eigen::Vector2d offset_at(const Eigen::Vector2d& xy_m) const;
};

struct Registration {
  std::filesystem::path world;   // absolute or relative to the process, resolved at load
  std::filesystem::path coarse;
  Eigen::Matrix<double, 2, 3> affine = Eigen::Matrix<double, 2, 3>::Zero();  // rows: col, row
  RegistrationWarp warp;

  // Continuous (col, row) of a world point: affine, then warp.
  Eigen::Vector2d cell_coords(const Eigen::Vector2d& xy_m) const;
  CellIndex cell_of(const Eigen::Vector2d& xy_m) const;  // floor of cell_coords
  // A world heading (yaw, CCW from world +x) on the coarse map: the affine's linear part applied
  // to (cos yaw, sin yaw) gives (dcol, drow), rounded to the nearest cardinal with E = +col and
  // N = -row (warp ignored). World y is up and rows go down, so with the usual y-flipping affine
  // world north (yaw pi/2) is coarse N.
  Heading heading_of(double yaw_rad) const;
};

// Paths in the file are resolved against the file's folder (and lexically normalised); the files
// themselves are not opened. Throws MapIoError naming the file and the key for a missing, unknown
// or malformed key, a non-finite or singular affine, a warp whose lists do not hold rows*cols
// values or whose step_m is not > 0, a YAML syntax error, or an unreadable file.
Registration read_registration(const std::filesystem::path& path);
// Validates like the reader, then writes atomically: paths relative to the file's folder when
// possible (relative inputs are taken against the working folder), numbers with max_digits10 so
// that reading back gives identical doubles, and the warp only when it is not empty().
// Throws MapIoError.
void write_registration(const Registration& reg, const std::filesystem::path& path);

}  // namespace cmn
