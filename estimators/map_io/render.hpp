#pragma once
// Pictures of coarse maps that a person can read: cells scaled up, a grid, optional row / column
// labels every few cells. Drawn on a Canvas with draw.hpp's primitives and font, without OpenCV
// (issue 14). Pure; any thread.

#include "estimators/coarse_map.hpp"

namespace cmn {

// Declared in estimators/map_io/image.hpp, which callers of render_preview include. Only declared
// here so that PreviewParams and PreviewLayout can be named next to image_file.hpp, whose
// read_image clashes with image.hpp's until issue 14 retires it.
struct Canvas;

struct PreviewParams {
  int cell_px = 0;        // pixels per cell, 1..64; 0 picks one so the long side is about 800 px
  bool grid = true;       // drawn only when cells are at least 4 px
  bool labels = true;     // row / col numbers every 10 cells along the left and top edges
};

struct PixelPoint {
  int x = 0;
  int y = 0;
  friend bool operator==(const PixelPoint&, const PixelPoint&) = default;
};

// Where render_preview puts things, so that callers can draw on top (paths, poses, beliefs).
struct PreviewLayout {
  int cell_px = 1;
  int left_px = 0;    // label margin left of the map (0 without labels)
  int top_px = 0;     // label margin above the map (0 without labels)
  int width_px = 0;   // the whole image
  int height_px = 0;
  // Top-left pixel of a cell; the cell covers cell_px x cell_px pixels from there.
  PixelPoint cell_origin(CellIndex c) const { return {left_px + c.col * cell_px, top_px + c.row * cell_px}; }
  // The cell's centre pixel (its top-left one of the middle four when cell_px is even).
  PixelPoint cell_centre(CellIndex c) const {
    const PixelPoint o = cell_origin(c);
    return {o.x + cell_px / 2, o.y + cell_px / 2};
  }
};

// Throws std::invalid_argument for an empty map, cell_px outside 0..64, or an image over 32767 px
// a side.
PreviewLayout preview_layout(const CoarseMap& map, const PreviewParams& params = {});

// An image laid out as preview_layout says: free white (255), occupied dark grey (40), unknown
// mid grey (160); grid lines light grey (200) on the first pixel row / column of every cell but
// the first, so cell centres always show the cell's colour; with labels, a white margin holding
// the numbers in black (every 10 cells, or every 20, 50, 100, ... when cells are too small for the
// numbers to fit) and a light grey frame around the map. Throws like preview_layout.
Canvas render_preview(const CoarseMap& map, const PreviewParams& params = {});

}  // namespace cmn
