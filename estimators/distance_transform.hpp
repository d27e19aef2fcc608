#pragma once
// Two image passes the map code needs at configure time, without OpenCV: an exact Euclidean
// distance transform and 8-connected component labelling, both on a row-major 8-bit mask.
//
// Units are pixels; a pixel (x, y) stands for its centre. Both functions are pure (no state, no
// threads, no I/O); they allocate their results, so they belong in constructors and tools, not on
// the control thread. Both throw std::invalid_argument if `mask.size() != width * height`, if a
// side is negative, or if a side exceeds kMaxSidePx.

#include <cstdint>
#include <vector>

namespace cmn {

// Sides up to this keep distance_to_zero()'s exact integer arithmetic far from overflow (its
// products stay below 2^51); map images are bounded at 20000 px (kMaxWorldImageSidePx).
inline constexpr int kMaxSidePx = 1 << 16;

// For each pixel, the Euclidean distance from its centre to the nearest pixel centre whose mask
// value is 0: 0 where mask == 0, sqrt(dx^2 + dy^2) elsewhere. If no pixel is 0 every distance is
// +infinity (OpenCV's distanceTransform reports about 3.2e7 there; callers clamp either).
//
// Felzenszwalb & Huttenlocher's separable transform: a column pass finds the vertical distance
// to the nearest 0, then a row pass takes the lower envelope of the parabolas
// (x - x')^2 + dy(x')^2. The envelope is built in exact integer arithmetic, so the squared
// distances are exact; only the final square root rounds (correctly, to float, for squared
// distances below 2^24). Same values as cv::distanceTransform(mask, d, DIST_L2,
// DIST_MASK_PRECISE, CV_32F). O(width x height).
std::vector<float> distance_to_zero(const std::vector<std::uint8_t>& mask, int width, int height);

// The 8-connected components of the non-zero pixels.
struct ComponentLabels {
  // Row-major, width x height: 0 for a zero pixel, else the component's label 1..count().
  std::vector<std::int32_t> labels;
  // Pixels per label, indexed by label; area_px[0] counts the zero pixels.
  std::vector<std::int32_t> area_px;

  // Number of components, not counting the background.
  int count() const { return static_cast<int>(area_px.size()) - 1; }
};

// Labels are numbered in the order cv::connectedComponentsWithStats(mask, ..., 8, CV_32S) gives
// them (OpenCV 4.6, whose default 8-connected algorithm scans 2 x 2 blocks): by the first 2 x 2
// block (x / 2, y / 2) in row-major block order that holds a pixel of the component. That is not
// quite raster order of the first pixel: a component starting at (0, 1) gets a smaller label than
// one starting at (5, 0). Callers that draw from the labels with a seeded RNG rely on this order.
// O(width x height), union-find with path halving.
ComponentLabels label_components_8(const std::vector<std::uint8_t>& mask, int width, int height);

}  // namespace cmn
