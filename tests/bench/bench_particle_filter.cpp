// The particle filter (issue 12): one update = predict + measure + resample on a 128 x 128 cell
// map of rooms, a 360-beam scan, the particles spread over the whole map (the start, when the
// measurement touches the most memory). Target: 10,000 particles <= 5 ms on one core with the
// likelihood field. The patch measurement (the thesis's MSE) runs beside it as the baseline.
// `allocs_per_iter` counts operator new calls on the benchmark thread and must stay 0.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>

#include "daemon/runtime/worker_pool.hpp"
#include "estimators/particle_filter.hpp"
#include "tests/support/coarse_raycast.hpp"

// tests/support/counting_new.hpp is included once per binary (bench_filter.cpp).
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn {
namespace {

// Rooms of 16 x 16 cells with a 3-cell door in each inner wall, and a pillar in every other room.
CoarseMap rooms_map(int side) {
  CoarseMap m(side, side);
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c) {
      const bool wall_r = r % 16 == 0 || r == side - 1;
      const bool wall_c = c % 16 == 0 || c == side - 1;
      const bool door_r = wall_r && c % 16 >= 7 && c % 16 <= 9 && r != 0 && r != side - 1;
      const bool door_c = wall_c && r % 16 >= 7 && r % 16 <= 9 && c != 0 && c != side - 1;
      const bool pillar = (r / 16 + c / 16) % 2 == 0 && r % 16 >= 4 && r % 16 <= 5 && c % 16 >= 4 && c % 16 <= 6;
      if (((wall_r || wall_c) && !door_r && !door_c) || pillar) m.set({r, c}, Cell::kOccupied);
    }
  return m;
}

// The timed loop: one update per iteration from the same spot, and the allocation counter.
void run_updates(benchmark::State& state, ParticleFilter& pf, const CoarseMap& map) {
  const Scan scan = testing::raycast_scan(map, 40.5, 41.5, 0.3, 0.3, 360);
  const Pose2 move(0.05, 0.0, 0.01);
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (auto _ : state) {
    pf.predict(move);
    benchmark::DoNotOptimize(pf.measure(scan));
    pf.resample(true);
  }
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pf.size()));
}

// Args: particles, measurement (0 likelihood field, 1 patch MSE).
void BM_ParticleFilterUpdate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const CoarseMap map = rooms_map(128);
  ParticleFilterParams p;
  p.min_particles = p.max_particles = p.initial_particles = n;
  p.measurement = state.range(1) == 0 ? ParticleMeasurement::kLikelihoodField : ParticleMeasurement::kPatchMse;
  ParticleFilter pf(map, p, 1);
  run_updates(state, pf, map);
}
BENCHMARK(BM_ParticleFilterUpdate)
    ->ArgsProduct({{1000, 10000, 50000}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

// The same update, likelihood field, with the measurement on a WorkerPool of `threads` threads
// (the worker's own included): how it scales. Args: particles, threads. Real time, not CPU time,
// is the figure (the helpers' CPU is not the benchmark thread's). Threads 1 is the same pool code
// with no helper, the baseline of the row.
void BM_ParticleFilterUpdateThreads(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const CoarseMap map = rooms_map(128);
  ParticleFilterParams p;
  p.min_particles = p.max_particles = p.initial_particles = n;
  ParticleFilter pf(map, p, 1);
  WorkerPool pool(static_cast<int>(state.range(1)));
  pf.set_parallel(&pool);
  run_updates(state, pf, map);
}
BENCHMARK(BM_ParticleFilterUpdateThreads)
    ->ArgsProduct({{10000, 50000}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Global seeding from the first scan (ParticleFilter::seed_from_scan), once per start or
// relocalization: the grid's size and its time. Args: 0 the scale known (one scale), 1 unknown
// in 0.2-1.0 m per cell; threads. Real time. `poses` is the grid as coarsened to its budget.
void BM_ParticleFilterSeed(benchmark::State& state) {
  const CoarseMap map = rooms_map(128);
  ParticleFilterParams p;
  if (state.range(0) == 0) p.scale_min_m_per_cell = p.scale_max_m_per_cell = 0.3;
  ParticleFilter pf(map, p, 1);
  WorkerPool pool(static_cast<int>(state.range(1)));
  pf.set_parallel(&pool);
  const Scan scan = testing::raycast_scan(map, 40.5, 41.5, 0.3, 0.3, 360);
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (auto _ : state) benchmark::DoNotOptimize(pf.seed_from_scan(scan));
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
  state.counters["poses"] = static_cast<double>(pf.seed_grid().poses);
  state.counters["per_cell_side"] = pf.seed_grid().per_cell_side;
  state.counters["yaw_steps"] = pf.seed_grid().yaw_steps;
  state.counters["scale_steps"] = pf.seed_grid().scale_steps;
}
BENCHMARK(BM_ParticleFilterSeed)->ArgsProduct({{0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMillisecond);

// The check for rivals before an arrival (ParticleFilter::check_rivals): eight scans of a drive
// scored at every pose of the seeding grid, the best refined, no reseeding. Args as
// BM_ParticleFilterSeed; the seeding is the baseline (one scan of 60 beams per pose against eight
// of 24 here).
void BM_ParticleFilterRivalCheck(benchmark::State& state) {
  const CoarseMap map = rooms_map(128);
  ParticleFilterParams p;
  if (state.range(0) == 0) p.scale_min_m_per_cell = p.scale_max_m_per_cell = 0.3;
  ParticleFilter pf(map, p, 1);
  WorkerPool pool(static_cast<int>(state.range(1)));
  pf.set_parallel(&pool);
  Pose2 odometry;
  for (int k = 0; k < p.rival_window_scans; ++k) {
    const double x_cells = 36.5 + k * 1.2;
    odometry = Pose2(x_cells * 0.3, -41.5 * 0.3, 0.3);
    pf.remember_scan(testing::raycast_scan(map, x_cells, 41.5, 0.3, 0.3, 360), odometry);
  }
  ParticleEstimate at;
  at.best.x_cells = 36.5 + (p.rival_window_scans - 1) * 1.2;
  at.best.y_cells = 41.5;
  at.best.yaw_rad = 0.3;
  at.best.scale_m_per_cell = 0.3;
  const std::size_t before = testing::g_allocations_on_this_thread;
  RivalCheck r;
  for (auto _ : state) benchmark::DoNotOptimize(r = pf.check_rivals(at, odometry, false));
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
  state.counters["poses"] = static_cast<double>(pf.seed_grid().poses);
  state.counters["contested"] = r.contested ? 1 : 0;
}
BENCHMARK(BM_ParticleFilterRivalCheck)->ArgsProduct({{0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMillisecond);

// estimate() on the same spread-out set: the clustering the navigator runs once per update.
void BM_ParticleFilterEstimate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  ParticleFilterParams p;
  p.min_particles = p.max_particles = p.initial_particles = n;
  ParticleFilter pf(rooms_map(128), p, 1);
  for (auto _ : state) benchmark::DoNotOptimize(pf.estimate());
}
BENCHMARK(BM_ParticleFilterEstimate)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cmn
