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
  // Bilinear offset (dcol, drow) in cells at a world point, clamped at the grid's edges.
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
  // A world heading (yaw) on the coarse map: the affine's linear part applied to the heading
  // vector, rounded to the nearest cardinal (warp ignored).
  Heading heading_of(double yaw_rad) const;
};

// Paths in the file are resolved against the file's folder. Throws MapIoError with the key.
Registration read_registration(const std::filesystem::path& path);
// Paths are written relative to the file's folder when possible. Throws MapIoError.
void write_registration(const Registration& reg, const std::filesystem::path& path);

}  // namespace cmn
