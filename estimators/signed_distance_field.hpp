#pragma once
// The coarse map's walls as a signed distance, in cells, sampled finer than the map: positive in
// free space (how far the nearest not-free cell is), negative inside walls (how far the nearest
// free cell is), 0 on the boundary. The particle filter's measurement reads it once per beam:
// a beam's end should lie on a wall boundary, and the middle of its ray in free space.
//
// Built once per map (O(cells x subsamples^2)); lookups are two multiplies and a load. Cells that
// are not free (occupied, and unknown) count as walls, as in every other CMN consumer; the
// outside of the map is wall too, and reads as `outside_cells` deep.

#include <cstddef>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

class SignedDistanceField {
 public:
  SignedDistanceField() = default;
  // `samples_per_cell` (1..16) pixels along each side of a cell. Throws std::invalid_argument for
  // an empty map or a sample count out of range.
  explicit SignedDistanceField(const CoarseMap& map, int samples_per_cell = 4);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int samples_per_cell() const { return per_cell_; }
  // What a point outside the map reads: a deep wall.
  static constexpr float kOutsideCells = -8.0f;

  // The sample holding a point in cell coordinates (see at()), or -1 outside the map: for
  // consumers that keep their own per-sample tables (ParticleFilter's beam likelihoods).
  std::ptrdiff_t index_of(double x_cells, double y_cells) const {
    const double px = x_cells * per_cell_;
    const double py = y_cells * per_cell_;
    // Compare as doubles first: a cast of a huge or NaN coordinate to int is undefined.
    if (!(px >= 0.0 && py >= 0.0 && px < width_ && py < height_)) return -1;
    return static_cast<std::ptrdiff_t>(py) * width_ + static_cast<std::ptrdiff_t>(px);
  }
  // The same in float, for the particle filter's inner loop.
  std::ptrdiff_t index_of(float x_cells, float y_cells) const {
    const float px = x_cells * static_cast<float>(per_cell_);
    const float py = y_cells * static_cast<float>(per_cell_);
    if (!(px >= 0.0f && py >= 0.0f && px < static_cast<float>(width_) && py < static_cast<float>(height_))) return -1;
    return static_cast<std::ptrdiff_t>(py) * width_ + static_cast<std::ptrdiff_t>(px);
  }
  std::size_t samples() const { return data_.size(); }
  float sample(std::size_t i) const { return data_[i]; }

  // The signed distance at a point in cell coordinates: x along columns (cell c spans [c, c+1)),
  // y along rows (row r spans [r, r+1), downwards). Nearest sample, no interpolation.
  float at(double x_cells, double y_cells) const {
    const std::ptrdiff_t i = index_of(x_cells, y_cells);
    return i < 0 ? kOutsideCells : data_[static_cast<std::size_t>(i)];
  }

 private:
  int rows_ = 0;
  int cols_ = 0;
  int per_cell_ = 1;
  int width_ = 0;
  int height_ = 0;
  std::vector<float> data_;  // height_ x width_, row-major
};

}  // namespace cmn
