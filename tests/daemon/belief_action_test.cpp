#include "daemon/planning/belief_action.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "daemon/planning/astar.hpp"
#include "tests/support/map_text.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;

// A corridor along row 1 with a side passage going down at column 4 to the goal (4, 4).
const CoarseMap kJunction = from_rows({
    "#########",
    "#.......#",
    "####.####",
    "####.####",
    "####.####",
    "#########",
});
constexpr CellIndex kGoal{4, 4};

TEST(BeliefAction, StateValuesCountStepsAndTurns) {
  BeliefActionPlanner planner;
  planner.set_goal(kJunction, kGoal);
  const std::vector<int> bfs = bfs_distances(kJunction, kGoal);
  for (int r = 0; r < kJunction.rows(); ++r)
    for (int c = 0; c < kJunction.cols(); ++c) EXPECT_EQ(planner.distance({r, c}), bfs[kJunction.index({r, c})]);
  EXPECT_EQ(planner.state_value(kGoal, Heading::kWest), 0.0);
  // (3, 4) one step north of the goal: facing S 1 step, facing E or W one turn more, N two.
  EXPECT_EQ(planner.state_value({3, 4}, Heading::kSouth), 1.0);
  EXPECT_EQ(planner.state_value({3, 4}, Heading::kEast), 2.0);
  EXPECT_EQ(planner.state_value({3, 4}, Heading::kNorth), 3.0);
  // At the junction (1, 4) the way is south; at (1, 2) it is east.
  EXPECT_EQ(planner.state_value({1, 4}, Heading::kSouth), 3.0);
  EXPECT_EQ(planner.state_value({1, 2}, Heading::kEast), 5.0);
  EXPECT_EQ(planner.state_value({1, 2}, Heading::kWest), 7.0);
}

TEST(BeliefAction, TheBeliefAsAWholeDecides) {
  // Facing east in the corridor: at the junction (1, 4) the best move is to turn right (south),
  // one cell before it, at (1, 3), it is forward. The belief's mass decides between them (values
  // summed as evaluate() sums them; evaluate() itself is checked below).
  BeliefActionPlanner planner;
  planner.set_goal(kJunction, kGoal);
  const auto values_for = [&](double at_junction) {
    BeliefActionValues v;
    const auto add = [&](CellIndex c, double p) {
      v.forward += p * (1.0 + planner.state_value(step(c, Heading::kEast), Heading::kEast));
      v.left += p * (1.0 + planner.state_value(c, Heading::kNorth));
      v.right += p * (1.0 + planner.state_value(c, Heading::kSouth));
    };
    add({1, 4}, at_junction);
    add({1, 3}, 1.0 - at_junction);
    return v;
  };
  EXPECT_EQ(BeliefActionPlanner::choose(values_for(0.9), true, Turn::kLeft), Action::kTurnRight);
  EXPECT_EQ(BeliefActionPlanner::choose(values_for(0.1), true, Turn::kLeft), Action::kForward);
}

TEST(BeliefAction, EvaluateWeighsEveryHeadingLayer) {
  // evaluate() is the belief-weighted sum of each action's value per state, written out here for
  // the uniform belief over all four heading layers.
  const CoarseMap map = kJunction;
  BeliefActionPlanner planner;
  planner.set_goal(map, kGoal);
  DiscreteBayesFilter f(map, DbfParams{});
  const BeliefActionValues v = planner.evaluate(f);
  BeliefActionValues expected;
  for (int l = 0; l < f.layers(); ++l) {
    const Heading h = f.layer_heading(l);
    const auto b = f.belief(l);
    for (int r = 0; r < map.rows(); ++r)
      for (int c = 0; c < map.cols(); ++c) {
        const double p = b[map.index({r, c})];
        if (p == 0.0) continue;
        const CellIndex ahead = step({r, c}, h);
        const double here = planner.state_value({r, c}, h);
        expected.forward += p * (1.0 + (map.is_free(ahead) ? planner.state_value(ahead, h) : here + 2.0));
        expected.left += p * (1.0 + planner.state_value({r, c}, turned_left(h)));
        expected.right += p * (1.0 + planner.state_value({r, c}, turned_right(h)));
        expected.reachable_mass += p;
      }
  }
  EXPECT_NEAR(v.forward, expected.forward, 1e-12);
  EXPECT_NEAR(v.left, expected.left, 1e-12);
  EXPECT_NEAR(v.right, expected.right, 1e-12);
  EXPECT_NEAR(v.reachable_mass, 1.0, 1e-12);
}

TEST(BeliefAction, ChooseHonoursABlockedWayAndTheTurnPreference) {
  BeliefActionValues v{1.0, 3.0, 3.0, 1.0};
  EXPECT_EQ(BeliefActionPlanner::choose(v, true, Turn::kRight), Action::kForward);
  EXPECT_EQ(BeliefActionPlanner::choose(v, false, Turn::kRight), Action::kTurnRight);  // a tie: the preference
  EXPECT_EQ(BeliefActionPlanner::choose(v, false, Turn::kLeft), Action::kTurnLeft);
  v.left = 2.0;
  EXPECT_EQ(BeliefActionPlanner::choose(v, false, Turn::kRight), Action::kTurnLeft);
}

TEST(BeliefAction, BadGoalOrMismatchedFilterIsRejected) {
  BeliefActionPlanner planner;
  EXPECT_THROW(planner.set_goal(kJunction, {0, 0}), std::invalid_argument);
  planner.set_goal(kJunction, kGoal);
  DiscreteBayesFilter other(from_rows({"...", "..."}), DbfParams{});
  EXPECT_THROW((void)planner.evaluate(other), std::invalid_argument);
  BeliefActionParams bad;
  bad.bump_penalty = -1.0;
  EXPECT_THROW(BeliefActionPlanner{bad}, std::invalid_argument);
}

}  // namespace
}  // namespace cmn
