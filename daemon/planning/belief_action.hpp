#pragma once
// The action that is best on average over the whole belief (QMDP, Littman et al. 1995), instead
// of the best action for the single most probable state. Along a corridor the belief often
// spreads over two or three neighbouring cells; planning for the mode alone then turns one cell
// early into a wall, marks the wrong cell blocked and loops (cmn-sim traces on mit_building31).
//
// With D the steps from each free cell to the goal (bfs_distances from the goal), a state (cell c,
// heading h) costs V(c, h) = D(c) + the quarter turns from h to the nearest heading that steps to a
// cell one closer (0 at the goal). An action's value in a state is one step plus the value of
// where it leads: forward to the cell ahead (or, when the map shows that cell blocked, staying
// put plus `bump_penalty`), a turn to the same cell with the turned heading. The action with the
// least belief-weighted value wins; ties go to forward, then to `prefer_turn`.
//
// Pure code: no allocation after construction (the distance field is refilled in place).

#include <cstdint>
#include <vector>

#include "daemon/planning/actions.hpp"
#include "estimators/coarse_map.hpp"
#include "estimators/discrete_bayes_filter.hpp"

namespace cmn {

struct BeliefActionParams {
  double bump_penalty = 2.0;       // extra cost of a forward move into a blocked cell
  double min_state_mass = 1e-6;    // states lighter than this are skipped (speed only)
};

struct BeliefActionValues {
  double forward = 0.0;
  double left = 0.0;
  double right = 0.0;
  double reachable_mass = 0.0;  // belief mass on cells from which the goal can be reached
};

class BeliefActionPlanner {
 public:
  explicit BeliefActionPlanner(const BeliefActionParams& params = {});

  // The goal's distance field on `map` (free cells traversable). Call again when the goal or the
  // map's blocked cells change; throws std::invalid_argument if the goal is not a free cell.
  void set_goal(const CoarseMap& map, CellIndex goal);

  // The expected value of each action under the belief (heading layers of `filter`, whose map must
  // have the size of the planner's).
  BeliefActionValues evaluate(const DiscreteBayesFilter& filter) const;

  // The best action; `forward_allowed` false (the scan shows the way ahead blocked) leaves only
  // the turns.
  static Action choose(const BeliefActionValues& v, bool forward_allowed, Turn prefer_turn);

  // Steps from `c` to the goal, -1 when unreachable or not free.
  int distance(CellIndex c) const;
  double state_value(CellIndex c, Heading h) const;

 private:
  BeliefActionParams params_;
  int rows_ = 0;
  int cols_ = 0;
  std::vector<int> distance_;
  std::vector<std::uint8_t> free_;
  // Per cell, the bit set of headings (1 << heading) whose step gets one closer to the goal.
  std::vector<std::uint8_t> downhill_;
  double unreachable_value_ = 0.0;
};

}  // namespace cmn
