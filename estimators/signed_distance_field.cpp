#include "estimators/signed_distance_field.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <stdexcept>
#include <string>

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
  cv::Mat free_mask(height_ + 2, width_ + 2, CV_8U, cv::Scalar(0));
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      if (!map.is_free({r, c})) continue;
      free_mask(cv::Rect(1 + c * per_cell_, 1 + r * per_cell_, per_cell_, per_cell_)).setTo(255);
    }
  }
  cv::Mat wall_mask;
  cv::bitwise_not(free_mask, wall_mask);
  // distanceTransform measures from each non-zero pixel to the nearest zero pixel (pixel centres,
  // exact Euclidean with DIST_MASK_PRECISE). Half a pixel moves the centre-to-centre distance to
  // the boundary between the two regions.
  cv::Mat to_wall, to_free;
  cv::distanceTransform(free_mask, to_wall, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  cv::distanceTransform(wall_mask, to_free, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  data_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  const float inv = 1.0f / static_cast<float>(per_cell_);
  for (int y = 0; y < height_; ++y) {
    const float* tw = to_wall.ptr<float>(y + 1) + 1;
    const float* tf = to_free.ptr<float>(y + 1) + 1;
    float* out = data_.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width_);
    for (int x = 0; x < width_; ++x) {
      // A map with no free cell has no free pixel: distanceTransform then reports a huge value.
      out[x] = tw[x] > 0.0f ? (tw[x] - 0.5f) * inv : -(std::min(tf[x], 1e6f) - 0.5f) * inv;
    }
  }
}

}  // namespace cmn
