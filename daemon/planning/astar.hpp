#pragma once
// A* on a coarse map: 4-connected, unit step cost, Manhattan heuristic (admissible and consistent
// on this grid), binary heap, deterministic tie-breaking. Pure code, reusable buffers: a planner
// object allocates on its first plan for a map size and not again.

#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn {

class AStar {
 public:
  explicit AStar(const CoarseMap& map);  // unknown cells are not traversable
  // Writes start..goal inclusive into `path` and returns true, or returns false (path empty) when
  // the goal is unreachable or either end is not a free cell.
  bool plan(CellIndex start, CellIndex goal, std::vector<CellIndex>& path);
  // Length in steps of the shortest path, or -1 if unreachable.
  int distance(CellIndex start, CellIndex goal);
};

// Breadth-first distances (in steps) from `from` to every cell; -1 where unreachable.
std::vector<int> bfs_distances(const CoarseMap& map, CellIndex from);

}  // namespace cmn
