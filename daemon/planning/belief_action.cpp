#include "daemon/planning/belief_action.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "daemon/planning/astar.hpp"

namespace cmn {

namespace {

constexpr Heading kHeadings[] = {Heading::kEast, Heading::kNorth, Heading::kWest, Heading::kSouth};

// Quarter turns between two headings: 0, 1 or 2.
int quarter_turns(Heading a, Heading b) {
  const int d = (static_cast<int>(a) - static_cast<int>(b) + 4) % 4;
  return d == 3 ? 1 : d;
}

}  // namespace

BeliefActionPlanner::BeliefActionPlanner(const BeliefActionParams& params) : params_(params) {
  if (!(params.bump_penalty >= 0.0)) throw std::invalid_argument("belief action: bump_penalty must be >= 0");
  if (!(params.min_state_mass >= 0.0 && params.min_state_mass < 1.0))
    throw std::invalid_argument("belief action: min_state_mass must be in [0, 1)");
}

void BeliefActionPlanner::set_goal(const CoarseMap& map, CellIndex goal) {
  if (!map.is_free(goal)) {
    throw std::invalid_argument("belief action: goal (" + std::to_string(goal.row) + ", " +
                                std::to_string(goal.col) + ") is not a free cell");
  }
  rows_ = map.rows();
  cols_ = map.cols();
  distance_ = bfs_distances(map, goal);
  free_.resize(distance_.size());
  downhill_.assign(distance_.size(), 0);
  int farthest = 0;
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c) {
      const CellIndex cell{r, c};
      const std::size_t i = map.index(cell);
      free_[i] = map.is_free(cell) ? 1 : 0;
      const int d = distance_[i];
      farthest = std::max(farthest, d);
      if (d <= 0) continue;
      for (const Heading h : kHeadings) {
        const CellIndex n = step(cell, h);
        if (map.in_bounds(n) && distance_[map.index(n)] == d - 1)
          downhill_[i] |= static_cast<std::uint8_t>(1u << static_cast<unsigned>(h));
      }
    }
  // Worse than any reachable state, by more than a detour could cost.
  unreachable_value_ = 2.0 * farthest + 10.0;
}

int BeliefActionPlanner::distance(CellIndex c) const {
  if (c.row < 0 || c.col < 0 || c.row >= rows_ || c.col >= cols_) return -1;
  return distance_[static_cast<std::size_t>(c.row) * cols_ + c.col];
}

double BeliefActionPlanner::state_value(CellIndex c, Heading h) const {
  const int d = distance(c);
  if (d < 0) return unreachable_value_;
  if (d == 0) return 0.0;
  const std::uint8_t down = downhill_[static_cast<std::size_t>(c.row) * cols_ + c.col];
  int turns = 2;
  for (const Heading to : kHeadings)
    if (down & (1u << static_cast<unsigned>(to))) turns = std::min(turns, quarter_turns(h, to));
  return d + turns;
}

BeliefActionValues BeliefActionPlanner::evaluate(const DiscreteBayesFilter& filter) const {
  if (filter.rows() != rows_ || filter.cols() != cols_) {
    throw std::invalid_argument("belief action: the filter's map is " + std::to_string(filter.rows()) + "x" +
                                std::to_string(filter.cols()) + ", the planner's " + std::to_string(rows_) +
                                "x" + std::to_string(cols_));
  }
  BeliefActionValues v;
  for (int l = 0; l < filter.layers(); ++l) {
    const Heading h = filter.layer_heading(l);
    const auto belief = filter.belief(l);
    for (int r = 0; r < rows_; ++r)
      for (int c = 0; c < cols_; ++c) {
        const double p = belief[static_cast<std::size_t>(r) * cols_ + c];
        if (p <= params_.min_state_mass) continue;
        const CellIndex cell{r, c};
        const CellIndex ahead = step(cell, h);
        const bool can_step = ahead.row >= 0 && ahead.col >= 0 && ahead.row < rows_ && ahead.col < cols_ &&
                              free_[static_cast<std::size_t>(ahead.row) * cols_ + ahead.col];
        const double here = state_value(cell, h);
        v.forward += p * (1.0 + (can_step ? state_value(ahead, h) : here + params_.bump_penalty));
        v.left += p * (1.0 + state_value(cell, turned_left(h)));
        v.right += p * (1.0 + state_value(cell, turned_right(h)));
        if (distance(cell) >= 0) v.reachable_mass += p;
      }
  }
  return v;
}

Action BeliefActionPlanner::choose(const BeliefActionValues& v, bool forward_allowed, Turn prefer_turn) {
  const Action preferred = prefer_turn == Turn::kLeft ? Action::kTurnLeft : Action::kTurnRight;
  const Action other = prefer_turn == Turn::kLeft ? Action::kTurnRight : Action::kTurnLeft;
  const double vp = prefer_turn == Turn::kLeft ? v.left : v.right;
  const double vo = prefer_turn == Turn::kLeft ? v.right : v.left;
  const Action turn = vo < vp ? other : preferred;
  if (!forward_allowed) return turn;
  return v.forward <= std::min(v.left, v.right) ? Action::kForward : turn;
}

}  // namespace cmn
