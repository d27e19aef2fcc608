#pragma once
// The picture behind `cmnctl snapshot`: the coarse map with the path, the goal and the estimate
// (a disc with a heading arrow), beside the belief of each heading layer as a heat map (2 x 2
// panels labelled E N W S, or one panel for a known heading), a title (mode, estimate,
// confidence, iteration, goal, scale) and a legend, both wrapped to the panels' width. Small maps
// are scaled up to at least 8 px per cell.
//
// Drawn on the status thread from a copied snapshot; pure. Drawn with estimators/map_io/draw.hpp
// and encoded by image.hpp's encode_png, so cmnd links no OpenCV (issue 14). The daemon writes no
// snapshot file: the PNG bytes go to the client, which writes them where it wants (docs/DESIGN.md
// §6.4).
//
// What could be shared later: tools/cmn-sim/render.cpp draws the same heat map and heading arrow
// for its trial strips (with OpenCV); both could move to estimators/map_io/ next to render_preview.

#include <cstdint>
#include <vector>

#include "daemon/status/snapshot.hpp"
#include "estimators/map_io/image.hpp"

namespace cmn::status {

// Colours of the marks, so tests and the legend agree.
inline constexpr Rgb kSnapshotEstimateRgb{255, 140, 0};  // orange
inline constexpr Rgb kSnapshotPathRgb{40, 150, 230};     // blue
inline constexpr Rgb kSnapshotGoalRgb{60, 170, 60};      // green

// Pixels per cell of the map panel for a map of this size (at least 8 up to 60 cells a side).
int snapshot_cell_px(const CoarseMap& map);

// Throws std::invalid_argument when the snapshot has no map, or a belief layer whose size is not
// rows * cols.
Canvas render_snapshot(const StatusSnapshot& s);
// The same as PNG bytes.
std::vector<std::uint8_t> encode_snapshot_png(const StatusSnapshot& s);

}  // namespace cmn::status
