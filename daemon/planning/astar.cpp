#include "daemon/planning/astar.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <queue>
#include <tuple>
#include <utility>

namespace cmn {
namespace {

// Neighbour offsets in heading order E, N, W, S (CoarseMap::neighbours4's order).
constexpr std::array<int, 4> kRowStep{0, -1, 0, 1};
constexpr std::array<int, 4> kColStep{1, 0, -1, 0};

}  // namespace

AStar::AStar(const CoarseMap& map) : rows_(map.rows()), cols_(map.cols()) {
  const std::size_t n = map.cells().size();
  free_.resize(n);
  std::transform(map.cells().begin(), map.cells().end(), free_.begin(),
                 [](Cell c) { return static_cast<std::uint8_t>(c == Cell::kFree ? 1 : 0); });
  visit_.assign(n, 0);
  g_.assign(n, 0);
  parent_.assign(n, -1);
}

bool AStar::free_cell(CellIndex c) const {
  return c.row >= 0 && c.col >= 0 && c.row < rows_ && c.col < cols_ &&
         free_[static_cast<std::size_t>(c.row * cols_ + c.col)] != 0;
}

int AStar::heuristic(int cell) const {
  return std::abs(cell / cols_ - goal_row_) + std::abs(cell % cols_ - goal_col_);
}

void AStar::begin_search() {
  stamp_ += 2;
  if (stamp_ < 2) {  // wrapped: old marks could now collide with the new stamp
    std::fill(visit_.begin(), visit_.end(), 0u);
    stamp_ = 2;
  }
  open_.clear();
}

bool AStar::search(CellIndex start, CellIndex goal) {
  if (!free_cell(start) || !free_cell(goal)) return false;
  begin_search();
  goal_row_ = goal.row;
  goal_col_ = goal.col;
  const std::uint32_t reached = stamp_, expanded = stamp_ + 1;
  // std::push_heap keeps the greatest on top, so "greater" here means "expand later".
  const auto later = [](const OpenEntry& a, const OpenEntry& b) {
    return std::tie(a.f, a.h, a.cell) > std::tie(b.f, b.h, b.cell);
  };
  const auto reach = [&](int cell, int g, int parent) {
    const auto i = static_cast<std::size_t>(cell);
    g_[i] = g;
    parent_[i] = parent;
    visit_[i] = reached;
    const int h = heuristic(cell);
    open_.push_back({g + h, h, cell});
    std::push_heap(open_.begin(), open_.end(), later);
  };

  const int goal_cell = goal.row * cols_ + goal.col;
  reach(start.row * cols_ + start.col, 0, -1);
  while (!open_.empty()) {
    std::pop_heap(open_.begin(), open_.end(), later);
    const int cell = open_.back().cell;
    open_.pop_back();
    const auto ci = static_cast<std::size_t>(cell);
    // A consistent heuristic closes each cell at its best g; later entries for it are stale.
    if (visit_[ci] == expanded) continue;
    visit_[ci] = expanded;
    if (cell == goal_cell) return true;
    const int row = cell / cols_, col = cell % cols_, g_next = g_[ci] + 1;
    for (std::size_t k = 0; k < kRowStep.size(); ++k) {
      const int r = row + kRowStep[k], c = col + kColStep[k];
      if (r < 0 || c < 0 || r >= rows_ || c >= cols_) continue;
      const int next = r * cols_ + c;
      const auto ni = static_cast<std::size_t>(next);
      if (free_[ni] == 0 || visit_[ni] == expanded) continue;
      if (visit_[ni] == reached && g_[ni] <= g_next) continue;
      reach(next, g_next, cell);
    }
  }
  return false;
}

bool AStar::plan(CellIndex start, CellIndex goal, std::vector<CellIndex>& path) {
  path.clear();
  if (!search(start, goal)) return false;
  for (int cell = goal.row * cols_ + goal.col; cell >= 0;
       cell = parent_[static_cast<std::size_t>(cell)]) {
    path.push_back({cell / cols_, cell % cols_});
  }
  std::reverse(path.begin(), path.end());
  return true;
}

int AStar::distance(CellIndex start, CellIndex goal) {
  if (!search(start, goal)) return -1;
  return g_[static_cast<std::size_t>(goal.row * cols_ + goal.col)];
}

std::vector<int> bfs_distances(const CoarseMap& map, CellIndex from) {
  std::vector<int> dist(map.cells().size(), -1);
  if (!map.is_free(from)) return dist;
  std::vector<CellIndex> queue;
  queue.reserve(map.cells().size());
  dist[map.index(from)] = 0;
  queue.push_back(from);
  std::array<CellIndex, 4> nb{};
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const CellIndex c = queue[head];
    const int d = dist[map.index(c)] + 1;
    const int count = map.neighbours4(c, nb);
    for (int k = 0; k < count; ++k) {
      const CellIndex n = nb[static_cast<std::size_t>(k)];
      if (map.at(n) != Cell::kFree || dist[map.index(n)] >= 0) continue;
      dist[map.index(n)] = d;
      queue.push_back(n);
    }
  }
  return dist;
}

std::vector<double> octile_distances(const CoarseMap& map, CellIndex from) {
  std::vector<double> dist(map.cells().size(), -1.0);
  if (!map.is_free(from)) return dist;
  using Entry = std::pair<double, int>;  // distance, cell index
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  dist[map.index(from)] = 0.0;
  open.push({0.0, static_cast<int>(map.index(from))});
  const double diagonal = std::sqrt(2.0);
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > dist[static_cast<std::size_t>(i)]) continue;  // a stale entry
    const CellIndex c{i / map.cols(), i % map.cols()};
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if (dr == 0 && dc == 0) continue;
        const CellIndex n{c.row + dr, c.col + dc};
        if (!map.is_free(n)) continue;
        if (dr != 0 && dc != 0 && (!map.is_free({c.row + dr, c.col}) || !map.is_free({c.row, c.col + dc}))) continue;
        const double nd = d + (dr != 0 && dc != 0 ? diagonal : 1.0);
        double& best = dist[map.index(n)];
        if (best >= 0.0 && best <= nd) continue;
        best = nd;
        open.push({nd, static_cast<int>(map.index(n))});
      }
    }
  }
  return dist;
}

}  // namespace cmn
