#pragma once
// The picture behind `cmnctl snapshot`: the coarse map with the path, the goal and the estimate
// (a disc with a heading arrow), beside the belief of each heading layer as a heat map (2 x 2
// panels labelled E N W S, or one panel for a known heading), a title line (mode, estimate,
// confidence, iteration) and a legend line. Small maps are scaled up to at least 8 px per cell.
//
// Drawn on the status thread from a copied snapshot; pure. The daemon writes no snapshot file:
// the PNG bytes go to the client, which writes them where it wants (docs/DESIGN.md §6.4).
//
// What could be shared later: tools/cmn-sim/render.cpp draws the same heat map and heading arrow
// for its trial strips; both could move to estimators/map_io/ next to render_preview.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/status/snapshot.hpp"

namespace cmn::status {

// Colours of the marks, BGR, so tests and the legend agree.
inline const cv::Scalar kSnapshotEstimateBgr(0, 140, 255);  // orange
inline const cv::Scalar kSnapshotPathBgr(230, 150, 40);     // blue
inline const cv::Scalar kSnapshotGoalBgr(60, 170, 60);      // green

// Pixels per cell of the map panel for a map of this size (at least 8 up to 60 cells a side).
int snapshot_cell_px(const CoarseMap& map);

// BGR image. Throws std::invalid_argument when the snapshot has no map, or a belief layer whose
// size is not rows * cols.
cv::Mat render_snapshot(const StatusSnapshot& s);
// The same as PNG bytes.
std::vector<std::uint8_t> encode_snapshot_png(const StatusSnapshot& s);

}  // namespace cmn::status
