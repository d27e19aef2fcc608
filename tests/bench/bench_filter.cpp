// Discrete Bayes filter: one iteration (measure a 128 px local occupancy, then a forward move) on
// random square maps, 4 heading layers or 1, beside the pixel-by-pixel reference. Targets:
// 256², 4 layers <= 1 ms; >= 300x faster than the reference on 128². `allocs_per_iter` counts
// operator new calls on the benchmark thread and must stay 0.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <random>
#include <vector>

#include "estimators/discrete_bayes_filter.hpp"
#include "estimators/scale_bank.hpp"
#include "tests/support/counting_new.hpp"  // the one inclusion in cmn_bench
#include "tests/support/naive_dbf.hpp"

namespace cmn {
namespace {

constexpr int kObsSidePx = 128;
constexpr double kPMove = 0.7;

CoarseMap dbf_bench_map(int side) {
  std::mt19937 rng(static_cast<unsigned>(side));
  CoarseMap m(side, side);
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c)
      if (rng() % 100u < 30u) m.set({r, c}, Cell::kOccupied);
  m.set({side / 2, side / 2}, Cell::kFree);
  return m;
}

LocalOccupancy dbf_bench_obs() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  LocalOccupancy o(LocalOccupancyParams{kObsSidePx, 0.01});
  for (float& v : o.data()) v = u(rng);
  return o;
}

void set_counters(benchmark::State& state, int side, int layers, std::size_t allocations) {
  const auto iterations = static_cast<double>(state.iterations());
  state.counters["allocs_per_iter"] = static_cast<double>(allocations) / iterations;
  state.counters["states"] = static_cast<double>(side) * side * layers;
  state.SetItemsProcessed(state.iterations() * side * side * layers);  // (cell, layer) per s
}

// Args: map side in cells, layers (4, or 1 for a known heading).
void BM_DiscreteBayesFilterIteration(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const int layers = static_cast<int>(state.range(1));
  DbfParams params;
  params.known_heading = layers == 1;
  DiscreteBayesFilter filter(dbf_bench_map(side), params);
  const LocalOccupancy obs = dbf_bench_obs();

  const std::size_t before = testing::allocations_on_this_thread();
  for (auto _ : state) {
    filter.measure(obs);
    filter.predict_forward(kPMove);
    benchmark::DoNotOptimize(filter.belief(0).data());
  }
  set_counters(state, side, layers, testing::allocations_on_this_thread() - before);
}
BENCHMARK(BM_DiscreteBayesFilterIteration)
    ->ArgsProduct({{32, 128, 256, 1024}, {4, 1}})
    ->Unit(benchmark::kMicrosecond);

// The same iteration from the definition (tests/support/naive_dbf.hpp); allocates freely.
void BM_DiscreteBayesFilterNaiveIteration(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const int layers = static_cast<int>(state.range(1));
  const CoarseMap map = dbf_bench_map(side);
  const LocalOccupancy obs = dbf_bench_obs();
  const DbfParams params;
  std::vector<Heading> headings = {Heading::kEast};
  if (layers == 4) headings = {Heading::kEast, Heading::kNorth, Heading::kWest, Heading::kSouth};
  testing::NaiveBelief belief = testing::naive_uniform(map, headings);

  const std::size_t before = testing::allocations_on_this_thread();
  for (auto _ : state) {
    testing::naive_measure(map, obs, params, belief);
    testing::naive_predict_forward(map, kPMove, belief);
    benchmark::DoNotOptimize(belief.layers[0].data());
  }
  set_counters(state, side, layers, testing::allocations_on_this_thread() - before);
}
BENCHMARK(BM_DiscreteBayesFilterNaiveIteration)
    ->ArgsProduct({{32, 128}, {4, 1}})
    ->Unit(benchmark::kMillisecond);

// The navigator's filter: 5x5 patch and 3x3 sub-cells per cell (9x the states of the thesis's
// filter), measure + a travel of 1.02 cells with 3% noise. Args: map side in cells, 4 layers.
void BM_SubcellFilterIteration(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  DbfParams params;
  params.gamma = 4.0;
  params.patch_cells = 5;
  params.subcells = 3;
  DiscreteBayesFilter filter(dbf_bench_map(side), params);
  const LocalOccupancy obs = dbf_bench_obs();
  filter.measure(obs);  // sizes the prefix-sum buffers

  const std::size_t before = testing::allocations_on_this_thread();
  for (auto _ : state) {
    filter.measure(obs);
    filter.predict_travel(1.02, 0.03);
    benchmark::DoNotOptimize(filter.belief(0).data());
  }
  set_counters(state, side, 4, testing::allocations_on_this_thread() - before);
  state.counters["states"] = static_cast<double>(side) * side * 4 * 9;
}
BENCHMARK(BM_SubcellFilterIteration)->Arg(32)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMicrosecond);

// The same filter with the prediction the navigator uses: a travel of 1.02 cells with 3% noise
// by odometry (predict_travel) instead of a p_move split. The baseline of BM_ScaleBankIteration.
void BM_DiscreteBayesFilterTravelIteration(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  DiscreteBayesFilter filter(dbf_bench_map(side), DbfParams{});
  const LocalOccupancy obs = dbf_bench_obs();
  const std::size_t before = testing::allocations_on_this_thread();
  for (auto _ : state) {
    filter.measure(obs);
    filter.predict_travel(1.02, 0.03);
    benchmark::DoNotOptimize(filter.belief(0).data());
  }
  set_counters(state, side, 4, testing::allocations_on_this_thread() - before);
}
BENCHMARK(BM_DiscreteBayesFilterTravelIteration)->Arg(256)->Unit(benchmark::kMicrosecond);

// The scale bank (estimators/scale_bank.hpp) on the thesis's filter (3 x 3 patch, one state per
// cell, 4 layers), one iteration = measure a 360-beam scan (each layer draws its own grid) + a
// 0.4 m travel, on a random 256² map. Arg: the layers kept updated: 13 is the whole default range
// 0.2-1.0 m per cell at ratio 1.15 with pruning off (the first iterations of a run, the worst
// case); 3 is a settled scale and its two neighbours (after pruning). The baseline is
// BM_DiscreteBayesFilterIteration/256/4 in the same run (the same filter without a scale belief).
void BM_ScaleBankIteration(benchmark::State& state) {
  const int layers = static_cast<int>(state.range(0));
  ScaleBankParams p;
  p.min_m_per_cell = layers == 13 ? 0.2 : 0.4 / 1.15;
  p.max_m_per_cell = layers == 13 ? 1.0 : 0.4 * 1.15;
  p.prune_below = 0.0;
  ScaleBank bank(dbf_bench_map(256), DbfParams{}, p, LocalOccupancyParams{kObsSidePx, 3 * 0.4 / kObsSidePx}, 0.4, {});
  Scan scan;
  for (int i = 0; i < 360; ++i) {
    scan.angles_rad.push_back(static_cast<float>(i * 3.14159265358979 / 180.0));
    scan.ranges_m.push_back(static_cast<float>(1.2 + 0.6 * ((i * 37) % 11) / 10.0));
  }
  bank.measure(scan);  // sizes the scratch scan
  const std::size_t before = testing::allocations_on_this_thread();
  for (auto _ : state) {
    bank.measure(scan);
    bank.predict_travel(0.4, 0.03);
    benchmark::DoNotOptimize(bank.marginal().belief(0).data());
  }
  set_counters(state, 256, 4, testing::allocations_on_this_thread() - before);
  state.counters["layers"] = bank.layers();
  state.counters["active_layers"] = bank.active_layers();
}
BENCHMARK(BM_ScaleBankIteration)->Arg(13)->Arg(3)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace cmn
