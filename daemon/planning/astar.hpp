#pragma once
// A* on a coarse map: 4-connected, unit step cost, Manhattan heuristic (admissible and consistent
// on this grid), binary heap, deterministic tie-breaking (lower f, then lower h, then lower cell
// index; neighbours in heading order E, N, W, S). Pure code, reusable buffers: the per-cell arrays
// are sized once at construction and reset by a search stamp rather than cleared, so a plan costs
// only the cells it touches; the open list keeps its capacity between plans.

#include <cstdint>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

class AStar {
 public:
  // Copies which cells are free (unknown cells are not traversable): later edits to `map` are not
  // seen, and `map` need not outlive the planner.
  explicit AStar(const CoarseMap& map);
  // Writes start..goal inclusive into `path` and returns true, or returns false (path empty) when
  // the goal is unreachable or either end is out of bounds or not a free cell. start == goal
  // gives the one-cell path. `path` keeps its capacity, so a reused vector stops allocating.
  bool plan(CellIndex start, CellIndex goal, std::vector<CellIndex>& path);
  // Length in steps of the shortest path, or -1 if unreachable (same rules as plan()).
  int distance(CellIndex start, CellIndex goal);

 private:
  struct OpenEntry {
    int f;
    int h;
    int cell;
  };
  // Runs the search; on success the goal's g and the parent chain are valid for this stamp.
  bool search(CellIndex start, CellIndex goal);
  void begin_search();
  bool free_cell(CellIndex c) const;
  int heuristic(int cell) const;

  int rows_ = 0;
  int cols_ = 0;
  int goal_row_ = 0;
  int goal_col_ = 0;
  std::vector<std::uint8_t> free_;      // 1 = traversable, row-major
  // visit_[i] == stamp_: reached in this search (g_, parent_ valid); == stamp_ + 1: expanded.
  // Anything else is stale from an earlier search, so starting a search is O(1).
  std::vector<std::uint32_t> visit_;
  std::vector<int> g_;           // steps from start
  std::vector<int> parent_;      // previous cell on the best path, -1 at the start
  std::vector<OpenEntry> open_;  // binary min-heap, lazy deletion of stale entries
  std::uint32_t stamp_ = 0;      // advances by 2 per search; the arrays are cleared on wrap
};

// Breadth-first distances (in steps) from `from` to every cell, row-major; -1 where unreachable
// or not free (all -1 when `from` is not a free cell). The reference A* is tested against.
std::vector<int> bfs_distances(const CoarseMap& map, CellIndex from);

// Shortest distances (in cells) from `from` to every cell when diagonal steps are allowed too
// (length sqrt 2, and only where both cells beside the diagonal are free: no corner cutting);
// -1 where unreachable or not free. Dijkstra. A robot that drives rather than steps can take such
// a path; cmn-sim measures SPL against it.
std::vector<double> octile_distances(const CoarseMap& map, CellIndex from);

}  // namespace cmn
