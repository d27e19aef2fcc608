#include "estimators/signed_distance_field.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/distance_transform.hpp"

namespace cmn {

SignedDistanceField::SignedDistanceField(const CoarseMap& map, int samples_per_cell)
    : rows_(map.rows()), cols_(map.cols()), per_cell_(samples_per_cell) {
  if (map.empty()) throw std::invalid_argument("signed distance field: the map is empty");
  if (samples_per_cell < 1 || samples_per_cell > 16) {
    throw std::invalid_argument("signed distance field: samples_per_cell " +
                                std::to_string(samples_per_cell) + " is outside 1..16");
  }
  width_ = cols_ * per_cell_;
  height_ = rows_ * per_cell_;
  // A one-pixel wall frame around the map, so that distances in free space also count the map's
  // edge, which is wall (CoarseMap::is_free).
  const int frame_width = width_ + 2;
  const int frame_height = height_ + 2;
  const auto frame_index = [frame_width](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(frame_width) +
           static_cast<std::size_t>(x);
  };
  std::vector<std::uint8_t> free_mask(frame_index(0, frame_height), 0);
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      if (!map.is_free({r, c})) continue;
      for (int y = 1 + r * per_cell_; y < 1 + (r + 1) * per_cell_; ++y) {
        std::fill_n(free_mask.data() + frame_index(1 + c * per_cell_, y), per_cell_, 1);
      }
    }
  }
  std::vector<std::uint8_t> wall_mask(free_mask.size());
  std::transform(free_mask.begin(), free_mask.end(), wall_mask.begin(), [](std::uint8_t is_free) {
    return static_cast<std::uint8_t>(is_free == 0 ? 1 : 0);
  });
  // Distances from each non-zero pixel to the nearest zero pixel, centre to centre, exact. Half a
  // pixel moves the centre-to-centre distance to the boundary between the two regions.
  const std::vector<float> to_wall = distance_to_zero(free_mask, frame_width, frame_height);
  const std::vector<float> to_free = distance_to_zero(wall_mask, frame_width, frame_height);
  data_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  const float inv = 1.0f / static_cast<float>(per_cell_);
  for (int y = 0; y < height_; ++y) {
    const float* tw = to_wall.data() + frame_index(1, y + 1);
    const float* tf = to_free.data() + frame_index(1, y + 1);
    float* out = data_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width_);
    for (int x = 0; x < width_; ++x) {
      // A map with no free cell has no free pixel: to_free is then +infinity everywhere.
      out[x] = tw[x] > 0.0f ? (tw[x] - 0.5f) * inv : -(std::min(tf[x], 1e6f) - 0.5f) * inv;
    }
  }
}

}  // namespace cmn
