#pragma once
// Pictures of coarse maps that a person can read: cells scaled up, a grid, optional row / column
// labels every few cells.

#include <opencv2/core.hpp>

#include "estimators/coarse_map.hpp"

namespace cmn {

struct PreviewParams {
  int cell_px = 0;        // pixels per cell, 1..64; 0 picks one so the long side is about 800 px
  bool grid = true;       // drawn only when cells are at least 4 px
  bool labels = true;     // row / col numbers every 10 cells along the left and top edges
};

// Where render_preview puts things, so that callers can draw on top (paths, poses, beliefs).
struct PreviewLayout {
  int cell_px = 1;
  int left_px = 0;  // label margin left of the map (0 without labels)
  int top_px = 0;   // label margin above the map (0 without labels)
  cv::Size size;    // the whole image
  // Top-left pixel of a cell; the cell covers cell_px x cell_px pixels from there.
  cv::Point cell_origin(CellIndex c) const {
    return {left_px + c.col * cell_px, top_px + c.row * cell_px};
  }
};

// Throws std::invalid_argument for an empty map, cell_px outside 0..64, or an image over 32767 px
// a side.
PreviewLayout preview_layout(const CoarseMap& map, const PreviewParams& params = {});

// BGR image laid out as preview_layout says: free white (255), occupied dark grey (40), unknown
// mid grey (160); grid lines light grey (200) on the first pixel row / column of every cell but
// the first, so cell centres always show the cell's colour; with labels, a white margin holding
// the numbers (every 10 cells, or every 20, 50, 100, ... when cells are too small for the numbers
// to fit) and a light grey frame around the map. Throws like preview_layout.
cv::Mat render_preview(const CoarseMap& map, const PreviewParams& params = {});

}  // namespace cmn
