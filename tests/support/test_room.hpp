#pragma once
// The continuous-mode tests' room: 11 x 14 cells, L-shaped with a pillar, a nook and a corridor
// that runs off the east edge, so that no two places look alike.

#include "estimators/coarse_map.hpp"
#include "tests/support/map_text.hpp"

namespace cmn::testing {

inline CoarseMap l_room() {
  return from_rows({
      "##############",
      "#............#",
      "#............#",
      "#...##.......#",
      "#...##.......#",
      "#............#",
      "#.......######",
      "#.......#.....",
      "#...........##",
      "#.......######",
      "#########.....",
  });
}

}  // namespace cmn::testing
