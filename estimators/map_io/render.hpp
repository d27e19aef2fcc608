#pragma once
// Pictures of coarse maps that a person can read: cells scaled up, a grid, optional row / column
// labels every few cells.

#include <opencv2/core.hpp>

#include "estimators/coarse_map.hpp"

namespace cmn {

struct PreviewParams {
  int cell_px = 0;        // pixels per cell; 0 picks one so the long side is about 800 px
  bool grid = true;
  bool labels = true;     // row / col numbers every 10 cells along the edges
};

// BGR image: free white, occupied dark grey, unknown mid grey, grid lines light grey.
cv::Mat render_preview(const CoarseMap& map, const PreviewParams& params = {});

}  // namespace cmn
