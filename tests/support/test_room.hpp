#pragma once
// The continuous-mode tests' room: 11 x 14 cells, L-shaped with a pillar, a nook and a corridor
// that runs off the east edge, so that no two places look alike; and mirror_room, where every
// place does.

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

// A plain 10 x 5 cell room: every place in it looks the same as its half-turn mirror about the
// centre (6, 3.5), for the tests of what happens when two places explain the data alike.
inline CoarseMap mirror_room() {
  return from_rows({
      "############",
      "#..........#",
      "#..........#",
      "#..........#",
      "#..........#",
      "#..........#",
      "############",
  });
}

}  // namespace cmn::testing
