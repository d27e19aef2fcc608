#include "daemon/planning/astar.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "daemon/planning/actions.hpp"

namespace cmn {
namespace {

// Portable across standard libraries: only mt19937's raw output is used.
CoarseMap random_map(std::mt19937& rng, int rows, int cols, unsigned obstacle_percent) {
  CoarseMap m(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (rng() % 100u < obstacle_percent) m.set({r, c}, Cell::kOccupied);
  return m;
}

CellIndex random_cell(std::mt19937& rng, const CoarseMap& m) {
  return {static_cast<int>(rng() % static_cast<unsigned>(m.rows())),
          static_cast<int>(rng() % static_cast<unsigned>(m.cols()))};
}

// A valid plan: starts and ends right, every step to a 4-neighbour, every cell free.
void expect_valid_path(const CoarseMap& m, const std::vector<CellIndex>& path, CellIndex start,
                       CellIndex goal) {
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.front(), start);
  EXPECT_EQ(path.back(), goal);
  for (std::size_t i = 0; i < path.size(); ++i) {
    EXPECT_TRUE(m.is_free(path[i])) << "cell " << i;
    if (i == 0) continue;
    const int manhattan = std::abs(path[i].row - path[i - 1].row) +
                          std::abs(path[i].col - path[i - 1].col);
    EXPECT_EQ(manhattan, 1) << "step " << i;
  }
}

TEST(AStar, MatchesBreadthFirstDistancesOnRandomMaps) {
  std::mt19937 rng(20240611u);
  int reachable = 0, unreachable = 0;
  std::vector<CellIndex> path;
  for (int trial = 0; trial < 60; ++trial) {
    const int rows = 2 + static_cast<int>(rng() % 40u), cols = 2 + static_cast<int>(rng() % 40u);
    const CoarseMap m = random_map(rng, rows, cols, static_cast<unsigned>(trial % 5) * 10u);
    AStar planner(m);  // reused for every query on this map: exercises the stamp reset
    for (int q = 0; q < 30; ++q) {
      const CellIndex start = random_cell(rng, m), goal = random_cell(rng, m);
      const std::vector<int> bfs = bfs_distances(m, start);
      const int expected = bfs[m.index(goal)];
      const bool found = planner.plan(start, goal, path);
      ASSERT_EQ(found, expected >= 0) << "trial " << trial << " query " << q;
      EXPECT_EQ(planner.distance(start, goal), expected);
      if (!found) {
        EXPECT_TRUE(path.empty());
        ++unreachable;
        continue;
      }
      ++reachable;
      expect_valid_path(m, path, start, goal);
      EXPECT_EQ(static_cast<int>(path.size()) - 1, expected);
    }
  }
  // The sample covers both outcomes in earnest.
  EXPECT_GT(reachable, 300);
  EXPECT_GT(unreachable, 300);
}

TEST(AStar, StartEqualsGoalIsAOneCellPath) {
  const CoarseMap m(3, 4);
  AStar planner(m);
  std::vector<CellIndex> path;
  ASSERT_TRUE(planner.plan({1, 2}, {1, 2}, path));
  EXPECT_EQ(path, (std::vector<CellIndex>{{1, 2}}));
  EXPECT_EQ(planner.distance({1, 2}, {1, 2}), 0);
}

TEST(AStar, EndsInWallsUnknownOrOutsideFail) {
  CoarseMap m(5, 5);
  m.set({2, 2}, Cell::kOccupied);
  m.set({0, 4}, Cell::kUnknown);
  AStar planner(m);
  std::vector<CellIndex> path{{9, 9}};  // stale content must be cleared
  EXPECT_FALSE(planner.plan({2, 2}, {0, 0}, path));
  EXPECT_TRUE(path.empty());
  EXPECT_FALSE(planner.plan({0, 0}, {2, 2}, path));
  EXPECT_FALSE(planner.plan({0, 0}, {0, 4}, path));
  EXPECT_FALSE(planner.plan({-1, 0}, {0, 0}, path));
  EXPECT_FALSE(planner.plan({0, 0}, {0, 5}, path));
  EXPECT_EQ(planner.distance({0, 0}, {2, 2}), -1);
  EXPECT_TRUE(planner.plan({0, 0}, {4, 4}, path));
}

TEST(AStar, UnknownCellsAreNotTraversable) {
  // A column of unknown cells splits the map.
  CoarseMap m(4, 5);
  for (int r = 0; r < 4; ++r) m.set({r, 2}, Cell::kUnknown);
  AStar planner(m);
  EXPECT_EQ(planner.distance({0, 0}, {0, 4}), -1);
  m.set({3, 2}, Cell::kFree);
  EXPECT_EQ(planner.distance({0, 0}, {0, 4}), -1);  // the planner copied the map
  EXPECT_EQ(AStar(m).distance({0, 0}, {0, 4}), 10);
}

TEST(AStar, PlansAreDeterministic) {
  std::mt19937 rng(7u);
  const CoarseMap m = random_map(rng, 30, 30, 15);
  AStar a(m), b(m);
  std::vector<CellIndex> pa, pb, pa_again;
  int compared = 0;
  for (int q = 0; q < 50; ++q) {
    const CellIndex s = random_cell(rng, m), g = random_cell(rng, m);
    const bool fa = a.plan(s, g, pa);
    ASSERT_EQ(fa, b.plan(s, g, pb));
    a.plan(g, s, pa_again);  // a different search in between must not change the next answer
    a.plan(s, g, pa_again);
    EXPECT_EQ(pa, pb);
    EXPECT_EQ(pa, pa_again);
    compared += fa ? 1 : 0;
  }
  EXPECT_GT(compared, 20);
}

TEST(AStar, OpenMapTieBreakIsLowerHThenLowerIndex) {
  // On an open map every monotone staircase is optimal (f = 10 throughout). Lower h first, then
  // the lower row-major index, runs east along row 0 before turning south: one fixed answer.
  const CoarseMap m(6, 6);
  AStar planner(m);
  std::vector<CellIndex> path;
  ASSERT_TRUE(planner.plan({0, 0}, {5, 5}, path));
  std::vector<CellIndex> expected;
  for (int c = 0; c <= 5; ++c) expected.push_back({0, c});
  for (int r = 1; r <= 5; ++r) expected.push_back({r, 5});
  EXPECT_EQ(path, expected);
}

TEST(AStar, BfsFromAWallIsAllUnreachable) {
  CoarseMap m(3, 3);
  m.set({1, 1}, Cell::kOccupied);
  for (int d : bfs_distances(m, {1, 1})) EXPECT_EQ(d, -1);
  const std::vector<int> d = bfs_distances(m, {0, 0});
  EXPECT_EQ(d[m.index({2, 2})], 4);
  EXPECT_EQ(d[m.index({1, 1})], -1);
}

TEST(AStar, OctileDistancesTakeDiagonalsButCutNoCorner) {
  CoarseMap m(5, 5);
  EXPECT_NEAR(octile_distances(m, {0, 0})[m.index({4, 4})], 4.0 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(octile_distances(m, {0, 0})[m.index({1, 4})], 3.0 + std::sqrt(2.0), 1e-12);
  // A wall cell beside the diagonal (1, 0) -> (0, 1): the way round is two straight steps.
  m.set({0, 0}, Cell::kOccupied);
  const std::vector<double> d = octile_distances(m, {1, 0});
  EXPECT_NEAR(d[m.index({0, 1})], 2.0, 1e-12);
  EXPECT_EQ(d[m.index({0, 0})], -1.0);
  for (double v : octile_distances(m, {0, 0})) EXPECT_EQ(v, -1.0);
  // Never longer than the 4-connected path, never shorter than the straight line.
  std::mt19937 rng(3);
  const CoarseMap r = random_map(rng, 20, 30, 25);
  for (int k = 0; k < 20; ++k) {
    const CellIndex a = random_cell(rng, r), b = random_cell(rng, r);
    const std::vector<int> bfs = bfs_distances(r, a);
    const std::vector<double> oct = octile_distances(r, a);
    const std::size_t i = r.index(b);
    EXPECT_EQ(bfs[i] < 0, oct[i] < 0);
    if (bfs[i] < 0) continue;
    EXPECT_LE(oct[i], bfs[i] + 1e-9);
    EXPECT_GE(oct[i], std::hypot(a.row - b.row, a.col - b.col) - 1e-9);
  }
}

TEST(Actions, HeadingBetweenNeighbours) {
  const CellIndex c{4, 4};
  for (Heading h : {Heading::kEast, Heading::kNorth, Heading::kWest, Heading::kSouth}) {
    EXPECT_EQ(heading_between(c, step(c, h)), h) << heading_name(h);
  }
  // Not neighbours: the larger displacement wins, the column on ties.
  EXPECT_EQ(heading_between(c, {0, 5}), Heading::kNorth);
  EXPECT_EQ(heading_between(c, {6, 2}), Heading::kWest);
  EXPECT_EQ(heading_between(c, {6, 6}), Heading::kEast);
  EXPECT_EQ(heading_between(c, c), Heading::kEast);
}

TEST(Actions, ActionTowardEveryFacingAndNeighbour) {
  const CellIndex c{4, 4};
  const std::array<Heading, 4> all{Heading::kEast, Heading::kNorth, Heading::kWest,
                                   Heading::kSouth};
  for (Heading facing : all) {
    for (Heading to : all) {
      const Action a = action_toward(facing, c, step(c, to));
      const auto f = static_cast<int>(facing), t = static_cast<int>(to);
      const int ccw_quarters = ((t - f) % 4 + 4) % 4;  // headings are counter-clockwise
      const Action expected = ccw_quarters == 0   ? Action::kForward
                              : ccw_quarters == 3 ? Action::kTurnRight
                                                  : Action::kTurnLeft;  // left, or U-turn
      EXPECT_EQ(a, expected) << heading_name(facing) << " -> " << heading_name(to);
    }
  }
  // Spot checks written out, so the table above cannot be wrong the same way as the code.
  EXPECT_EQ(action_toward(Heading::kEast, c, {3, 4}), Action::kTurnLeft);   // north of east
  EXPECT_EQ(action_toward(Heading::kEast, c, {5, 4}), Action::kTurnRight);  // south
  EXPECT_EQ(action_toward(Heading::kNorth, c, {4, 5}), Action::kTurnRight);
  EXPECT_EQ(action_toward(Heading::kSouth, c, {3, 4}), Action::kTurnLeft);  // U-turn
  EXPECT_EQ(action_toward(Heading::kWest, c, {4, 3}), Action::kForward);
}

TEST(Actions, Names) {
  EXPECT_STREQ(action_name(Action::kForward), "forward");
  EXPECT_STREQ(action_name(Action::kTurnLeft), "turn_left");
  EXPECT_STREQ(action_name(Action::kTurnRight), "turn_right");
}

}  // namespace
}  // namespace cmn
