#include "daemon/planning/actions.hpp"

#include <cstdlib>

namespace cmn {

const char* action_name(Action a) {
  switch (a) {
    case Action::kForward:
      return "forward";
    case Action::kTurnLeft:
      return "turn_left";
    case Action::kTurnRight:
      return "turn_right";
  }
  return "unknown";
}

Heading heading_between(CellIndex from, CellIndex to) {
  const int d_row = to.row - from.row, d_col = to.col - from.col;
  if (std::abs(d_col) >= std::abs(d_row)) return d_col >= 0 ? Heading::kEast : Heading::kWest;
  return d_row < 0 ? Heading::kNorth : Heading::kSouth;
}

Action action_toward(Heading facing, CellIndex from, CellIndex next) {
  const Heading wanted = heading_between(from, next);
  if (wanted == facing) return Action::kForward;
  if (wanted == turned_right(facing)) return Action::kTurnRight;
  return Action::kTurnLeft;  // a quarter turn left, or the first half of a U-turn
}

}  // namespace cmn
