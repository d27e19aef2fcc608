// WorldSim costs on aws_small_house (500 x 500 px at 0.05 m/px): the batch simulator needs
// >= 1,000 actions per second per core, each a scan plus an action.

#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "estimators/map_io/world_map.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn {
namespace {

const WorldMap& small_house() {
  static const WorldMap world =
      load_world_map(std::filesystem::path(CMN_SOURCE_DIR) / "configs/maps/aws_small_house.yaml");
  return world;
}

SimParams bench_params() {
  SimParams p;
  p.lidar.dropout_probability = 0.01;
  p.invisible_fraction = 0.2;
  return p;
}

// One 360-beam scan, cycling over 64 random free poses.
void BM_WorldSimScan360(benchmark::State& state) {
  WorldSim sim(small_house(), bench_params(), 1);
  std::mt19937_64 rng(2);
  std::vector<Pose2> poses;
  for (int k = 0; k < 64; ++k) poses.push_back(sim.sample_free_pose(rng));
  Scan scan;
  std::size_t k = 0;
  for (auto _ : state) {
    sim.set_pose(poses[k++ % poses.size()]);
    sim.scan(scan);
    benchmark::DoNotOptimize(scan.ranges_m.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WorldSimScan360);

// One forward(0.4 m) with default noise: about 40 collision checks of 1 cm steps.
void BM_WorldSimForward04(benchmark::State& state) {
  WorldSim sim(small_house(), bench_params(), 1);
  std::mt19937_64 rng(3);
  std::vector<Pose2> poses;
  for (int k = 0; k < 64; ++k) poses.push_back(sim.sample_free_pose(rng));
  std::size_t k = 0;
  for (auto _ : state) {
    sim.set_pose(poses[k++ % poses.size()]);
    benchmark::DoNotOptimize(sim.forward(0.4));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WorldSimForward04);

// Construction: world copy, invisible-obstacle labelling, clearance transform, room check.
void BM_WorldSimConstruct(benchmark::State& state) {
  const WorldMap& world = small_house();
  std::uint64_t seed = 0;
  for (auto _ : state) {
    WorldSim sim(world, bench_params(), ++seed);
    benchmark::DoNotOptimize(sim.pose());
  }
}
BENCHMARK(BM_WorldSimConstruct)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cmn
