#pragma once
// The discrete actions of CMN and how a planned path becomes one (seed §2.3).

#include <cstdint>

#include "estimators/coarse_map.hpp"

namespace cmn {

enum class Action : std::uint8_t { kForward, kTurnLeft, kTurnRight };
const char* action_name(Action a);

// The first action that follows a path step from `from` to the 4-neighbour `next` when facing
// `facing`: forward if `next` is ahead, else the turn toward it (turn left for a U-turn).
Action action_toward(Heading facing, CellIndex from, CellIndex next);

// The heading from a cell to its 4-neighbour. Total for other pairs too: the heading of the
// larger displacement component, the column winning ties (so kEast for to == from).
Heading heading_between(CellIndex from, CellIndex to);

}  // namespace cmn
