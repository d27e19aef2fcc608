#pragma once
// Near-symmetries of a coarse map: rigid motions of the grid (a quarter-turn rotation and a
// translation) that map the free space onto itself almost everywhere. A robot that sees only its
// surroundings cannot tell a state from its image under such a motion, whatever it does: the
// TurtleBot3 world, a hexagon with a 3 x 3 grid of pillars, is symmetric under a half turn, and a
// filter that ends confident there is confident on rounding artefacts of the coarse map
// (docs/accuracy.md §4: 40% false arrivals). The navigator refuses to declare arrival at a goal
// whose image is elsewhere and reports "ambiguous" instead.
//
// Pure function of the map; no I/O.

#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

struct MapTwin {
  int quarter_turns = 0;  // 1..3, counter-clockwise as displayed (row 0 at the top)
  int drow = 0, dcol = 0;  // translation applied after the rotation about cell (0, 0)
  double agreement = 0.0;  // share of free cells whose image is a free cell, in [0, 1]

  CellIndex apply(CellIndex c) const;
  Heading apply(Heading h) const;
};

// Every rotation by one, two or three quarter turns, with the translation (searched within
// `slack_cells` of the one that maps the free cells' bounding box onto itself) under which at
// least `min_agreement` of the free cells land on free cells, in both directions (the image of
// the free space covers the free space as well). Best translation per rotation; sorted by
// agreement, highest first. Throws std::invalid_argument for min_agreement outside (0, 1] or a
// negative slack.
std::vector<MapTwin> find_map_twins(const CoarseMap& map, double min_agreement = 0.95, int slack_cells = 2);

}  // namespace cmn
