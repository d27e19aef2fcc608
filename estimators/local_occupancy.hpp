#pragma once
// Local occupancy: a square, robot-centred grid with the robot facing east (+col), 1 = free,
// 0 = occupied, values in [0, 1] when soft. 128 px at 0.01 m/px by default (docs/DESIGN.md §5).
// A pixel holding exactly kOccupancyUnknown is one the sensors said nothing about (a depth
// camera's blind side, a hole in its image): the filters leave it out of the comparison, neither
// free nor occupied. The LiDAR's grid never holds it (scan_occupancy.hpp draws only 0 and 1).

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {

inline constexpr float kOccupancyUnknown = 0.5f;

struct LocalOccupancyParams {
  int size_px = 128;          // side of the square grid, pixels (8..4096)
  double m_per_px = 0.01;     // metres per pixel (> 0)
};

class LocalOccupancy {
 public:
  LocalOccupancy() : LocalOccupancy(LocalOccupancyParams{}) {}
  // Every pixel starts at `fill` (1 = free). Throws std::invalid_argument on bad params.
  explicit LocalOccupancy(const LocalOccupancyParams& params, float fill = 1.0f)
      : params_(params) {
    if (params.size_px < 8 || params.size_px > 4096) {
      throw std::invalid_argument("local occupancy size_px " + std::to_string(params.size_px) +
                                  " is outside 8..4096");
    }
    if (!(params.m_per_px > 0.0)) {
      throw std::invalid_argument("local occupancy m_per_px must be > 0");
    }
    data_.assign(static_cast<std::size_t>(params.size_px) * static_cast<std::size_t>(params.size_px),
                 fill);
  }

  const LocalOccupancyParams& params() const { return params_; }
  int size_px() const { return params_.size_px; }
  double m_per_px() const { return params_.m_per_px; }
  double side_m() const { return params_.size_px * params_.m_per_px; }

  // Row 0 is the top of the grid; the robot faces +col (image right) and +row is its right side.
  float at(int row, int col) const { return data_[index(row, col)]; }
  void set(int row, int col, float v) { data_[index(row, col)] = v; }
  bool in_bounds(int row, int col) const {
    return row >= 0 && col >= 0 && row < params_.size_px && col < params_.size_px;
  }

  // The pixel holding a point given in the robot frame (x forward, y left, metres). The robot
  // sits at the grid centre, the corner shared by the four central pixels for even sizes.
  Eigen::Vector2i pixel_of(const Eigen::Vector2d& p_robot_m) const {
    const double half = 0.5 * params_.size_px;
    const double col = half + p_robot_m.x() / params_.m_per_px;
    const double row = half - p_robot_m.y() / params_.m_per_px;
    return {static_cast<int>(std::floor(row)), static_cast<int>(std::floor(col))};
  }

  const std::vector<float>& data() const { return data_; }
  std::vector<float>& data() { return data_; }

 private:
  std::size_t index(int row, int col) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(params_.size_px) +
           static_cast<std::size_t>(col);
  }

  LocalOccupancyParams params_;
  std::vector<float> data_;
};

}  // namespace cmn
