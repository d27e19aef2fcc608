// Planning and scan-processing costs: A* corner to corner on 512 x 512 maps, scan -> local
// occupancy for a 720-beam scan, dominant wall direction for a 360-beam scan.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "daemon/planning/astar.hpp"
#include "estimators/scan_occupancy.hpp"
#include "estimators/wall_direction.hpp"

namespace cmn {
namespace {

constexpr int kSide = 512;

CoarseMap random_obstacles_map(unsigned obstacle_percent, unsigned seed) {
  std::mt19937 rng(seed);
  CoarseMap m(kSide, kSide);
  for (int r = 0; r < kSide; ++r)
    for (int c = 0; c < kSide; ++c)
      if (rng() % 100u < obstacle_percent) m.set({r, c}, Cell::kOccupied);
  m.set({0, 0}, Cell::kFree);
  m.set({kSide - 1, kSide - 1}, Cell::kFree);
  return m;
}

// A perfect maze (randomised depth-first carving) on the odd cells, walls 1 cell thick: one long
// winding corridor system, the worst case for a heuristic search.
CoarseMap maze_map(unsigned seed) {
  std::mt19937 rng(seed);
  CoarseMap m(kSide, kSide, Cell::kOccupied);
  const int rooms = (kSide - 1) / 2;  // room (i, j) sits at cell (2i + 1, 2j + 1)
  std::vector<bool> visited(static_cast<std::size_t>(rooms * rooms), false);
  std::vector<std::array<int, 2>> stack{{0, 0}};
  visited[0] = true;
  m.set({1, 1}, Cell::kFree);
  constexpr std::array<std::array<int, 2>, 4> kSteps{{{0, 1}, {-1, 0}, {0, -1}, {1, 0}}};
  while (!stack.empty()) {
    const auto [i, j] = stack.back();
    std::array<std::array<int, 2>, 4> options{};
    std::size_t n = 0;
    for (const auto& s : kSteps) {
      const int ni = i + s[0], nj = j + s[1];
      if (ni < 0 || nj < 0 || ni >= rooms || nj >= rooms) continue;
      if (!visited[static_cast<std::size_t>(ni * rooms + nj)]) options[n++] = {ni, nj};
    }
    if (n == 0) {
      stack.pop_back();
      continue;
    }
    const auto [ni, nj] = options[rng() % n];
    visited[static_cast<std::size_t>(ni * rooms + nj)] = true;
    m.set({i + ni + 1, j + nj + 1}, Cell::kFree);  // the wall between the two rooms
    m.set({2 * ni + 1, 2 * nj + 1}, Cell::kFree);
    stack.push_back({ni, nj});
  }
  return m;
}

void run_astar(benchmark::State& state, const CoarseMap& map, CellIndex start, CellIndex goal) {
  AStar planner(map);
  std::vector<CellIndex> path;
  planner.plan(start, goal, path);  // first plan sizes the open list
  for (auto _ : state) {
    benchmark::DoNotOptimize(planner.plan(start, goal, path));
    benchmark::ClobberMemory();
  }
  state.counters["path_cells"] = static_cast<double>(path.size());
}

void BM_AStar512RandomObstacles20CornerToCorner(benchmark::State& state) {
  const CoarseMap map = random_obstacles_map(20, 1234u);
  run_astar(state, map, {0, 0}, {kSide - 1, kSide - 1});
}
BENCHMARK(BM_AStar512RandomObstacles20CornerToCorner)->Unit(benchmark::kMillisecond);

void BM_AStar512MazeCornerToCorner(benchmark::State& state) {
  const CoarseMap map = maze_map(1234u);
  run_astar(state, map, {1, 1}, {kSide - 3, kSide - 3});
}
BENCHMARK(BM_AStar512MazeCornerToCorner)->Unit(benchmark::kMillisecond);

// A 720-beam scan inside a 0.9 m x 0.8 m box around the robot: every return lands inside the
// default 1.28 m grid, so every ray is drawn (the costly case).
Scan small_box_scan(int beams) {
  constexpr double kPi = std::numbers::pi;
  constexpr double kAhead = 0.4, kBehind = 0.5, kLeft = 0.45, kRight = 0.35;
  Scan s;
  for (int i = 0; i < beams; ++i) {
    const double a = -kPi + 2.0 * kPi * i / beams, c = std::cos(a), sn = std::sin(a);
    double r = std::numeric_limits<double>::infinity();
    if (c > 0) r = std::min(r, kAhead / c);
    if (c < 0) r = std::min(r, -kBehind / c);
    if (sn > 0) r = std::min(r, kLeft / sn);
    if (sn < 0) r = std::min(r, -kRight / sn);
    s.angles_rad.push_back(static_cast<float>(a));
    s.ranges_m.push_back(static_cast<float>(r));
  }
  return s;
}

void run_scan_occupancy(benchmark::State& state, const ScanOccupancyParams& params) {
  const Scan scan = small_box_scan(720);
  LocalOccupancy grid;
  int rays = 0;
  for (auto _ : state) {
    rays = scan_to_local_occupancy(scan, params, grid);
    benchmark::DoNotOptimize(grid.data().data());
    benchmark::ClobberMemory();
  }
  state.counters["rays"] = rays;
}

void BM_ScanOccupancy720BeamsThin(benchmark::State& state) { run_scan_occupancy(state, {}); }
BENCHMARK(BM_ScanOccupancy720BeamsThin)->Unit(benchmark::kMicrosecond);

void BM_ScanOccupancy720BeamsWide3(benchmark::State& state) {
  ScanOccupancyParams p;
  p.ray_width_px = 3;
  run_scan_occupancy(state, p);
}
BENCHMARK(BM_ScanOccupancy720BeamsWide3)->Unit(benchmark::kMicrosecond);

void BM_ScanOccupancy720BeamsConical(benchmark::State& state) {
  ScanOccupancyParams p;
  p.conical_rays = true;
  run_scan_occupancy(state, p);
}
BENCHMARK(BM_ScanOccupancy720BeamsConical)->Unit(benchmark::kMicrosecond);

// 360 beams in a 5 m x 4 m room, robot off-centre and turned, 2 cm noise.
void BM_WallDirection360Beams(benchmark::State& state) {
  constexpr double kPi = std::numbers::pi;
  constexpr double kYaw = 0.3, kX = 1.7, kY = 1.2, kW = 5.0, kH = 4.0;
  std::mt19937 rng(11u);
  std::normal_distribution<double> noise(0.0, 0.02);
  Scan scan;
  for (int i = 0; i < 360; ++i) {
    const double a = -kPi + 2.0 * kPi * i / 360, c = std::cos(kYaw + a), s = std::sin(kYaw + a);
    double r = std::numeric_limits<double>::infinity();
    if (c > 0) r = std::min(r, (kW - kX) / c);
    if (c < 0) r = std::min(r, -kX / c);
    if (s > 0) r = std::min(r, (kH - kY) / s);
    if (s < 0) r = std::min(r, -kY / s);
    scan.angles_rad.push_back(static_cast<float>(a));
    scan.ranges_m.push_back(static_cast<float>(r + noise(rng)));
  }
  for (auto _ : state) benchmark::DoNotOptimize(dominant_wall_direction_rad(scan));
}
BENCHMARK(BM_WallDirection360Beams)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace cmn
