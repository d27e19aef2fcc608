// Depth image -> partial local occupancy (issue 13): a D435-sized Z16 frame (848 x 480) of a room
// (walls 1-2.5 m away, a table top at 0.7-0.75 m, the floor), the camera level at 0.3 m, into the
// default 128 px grid. Target: <= 3 ms on one core. The baseline in the same run is the thesis's
// path on the same frame: back-project every pixel to a cloud, then flatten it
// (thesis_cloud_to_local_occupancy). `allocs_per_iter` counts operator new calls and must stay 0
// for the image path.

#include <benchmark/benchmark.h>

#include <array>
#include <random>
#include <span>
#include <vector>

#include "estimators/depth_occupancy.hpp"
#include "estimators/observation.hpp"
#include "estimators/occupancy_fusion.hpp"
#include "estimators/scale_bank.hpp"
#include "hal/sim/depth_camera_sim.hpp"
#include "tests/support/depth_render.hpp"
#include "tests/support/walled_room.hpp"

// tests/support/counting_new.hpp is included once per binary (bench_filter.cpp).
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn {
namespace {

DepthOccupancyParams camera(int decimation) {
  DepthOccupancyParams p;
  p.intrinsics = testing::d435_848x480();
  p.mount.z_m = 0.3;
  p.decimation = decimation;
  return p;
}

const testing::DepthFrame& room_frame() {
  static const testing::DepthFrame f = testing::render_depth(
      {{2.5, 2.6, -3.0, 3.0, 0.0, 2.5}, {0.0, 2.6, 1.0, 1.1, 0.0, 2.5}, {0.0, 2.6, -1.6, -1.5, 0.0, 2.5},
       {1.2, 1.9, -0.4, 0.5, 0.70, 0.75}},
      camera(1).intrinsics, camera(1).mount, 848, 480);
  return f;
}

// Arg: decimation.
void BM_DepthOccupancy(benchmark::State& state) {
  const auto& frame = room_frame();
  DepthOccupancy occ(camera(static_cast<int>(state.range(0))), 848, 480);
  LocalOccupancy grid;
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (auto _ : state) benchmark::DoNotOptimize(occ.build(frame.view(), grid));
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_DepthOccupancy)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The thesis's path: the cloud (as depth_image_proc makes it), then its flattening.
void BM_DepthOccupancyThesisCloud(benchmark::State& state) {
  const auto& frame = room_frame();
  const DepthIntrinsics in = camera(1).intrinsics;
  std::vector<std::array<float, 3>> cloud;
  cloud.reserve(848 * 480);
  LocalOccupancy grid;
  for (auto _ : state) {
    cloud.clear();
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u < 848; ++u) {
        const float z = static_cast<float>(frame.view().at(u, v)) * 0.001f;
        if (z <= 0.0f) continue;
        cloud.push_back({static_cast<float>((u - in.ppx_px) / in.fx_px) * z,
                         static_cast<float>((v - in.ppy_px) / in.fy_px) * z, z});
      }
    }
    thesis_cloud_to_local_occupancy(cloud, grid);
    benchmark::DoNotOptimize(grid.data().data());
  }
  state.counters["points"] = static_cast<double>(cloud.size());
}
BENCHMARK(BM_DepthOccupancyThesisCloud)->Unit(benchmark::kMillisecond);

// A pivot panorama's fusion: four 128 px views rotated into one frame, then the corner fill.
void BM_PanoramaFuse(benchmark::State& state) {
  const auto& frame = room_frame();
  DepthOccupancy occ(camera(1), 848, 480);
  std::vector<LocalOccupancy> views(4);
  for (auto& v : views) occ.build(frame.view(), v);
  const LocalOccupancy* ptrs[] = {&views[0], &views[1], &views[2], &views[3]};
  const double yaws[] = {0.0, 1.5707963267948966, 3.141592653589793, 4.71238898038469};
  LocalOccupancy pano;
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (auto _ : state) {
    fuse_views(ptrs, yaws, pano);
    benchmark::DoNotOptimize(fill_corners(pano));
  }
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PanoramaFuse)->Unit(benchmark::kMillisecond);

// A panorama of four copies of `frame` a quarter turn apart, as rays.
std::array<PlacedDepthView, 4> quarter_turn_views(DepthOccupancy& occ, const testing::DepthFrame& frame,
                                                  std::array<DepthRays, 4>& rays) {
  std::array<PlacedDepthView, 4> views;
  for (std::size_t k = 0; k < 4; ++k) {
    occ.extract(frame.view(), rays[k]);
    views[k] = {&rays[k], static_cast<double>(k) * 1.5707963267948966};
  }
  return views;
}

// The same four views as rays (DepthOccupancy::extract) drawn into one grid by the observation
// drawer, as the scale bank does once per scale hypothesis: the baseline is BM_PanoramaFuse.
void BM_PanoramaDrawFromRays(benchmark::State& state) {
  const auto& frame = room_frame();
  DepthOccupancy occ(camera(1), 848, 480);
  std::array<DepthRays, 4> rays;
  const std::array<PlacedDepthView, 4> views = quarter_turn_views(occ, frame, rays);
  ObservationDrawer drawer;
  LocalOccupancy pano;
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (auto _ : state) {
    drawer.draw(Observation{nullptr, views}, 1.0, pano);
    benchmark::DoNotOptimize(pano.data().data());
  }
  state.counters["allocs_per_iter"] =
      static_cast<double>(testing::g_allocations_on_this_thread - before) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PanoramaDrawFromRays)->Unit(benchmark::kMillisecond);

// One measurement of the navigator's scale bank (11 scales 0.2-0.8 m per cell, 5 x 5 patch, 3
// sub-cells: the daemon's defaults) on a 40 x 40 room of random blocks. Arg: 0 the LiDAR's
// 360-beam scan (the baseline), 1 the depth panorama (4 views from 848 x 480 frames: their
// extraction included), 2 both fused. The panorama's processing is this plus nothing: it runs
// while the robot pivots (seconds per CMN step: docs/benchmarks.md).
void BM_ScaleBankPanoramaMeasure(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  CoarseMap map(40, 40);
  std::mt19937 rng(3);
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 40; ++c)
      map.set({r, c}, r == 0 || c == 0 || r == 39 || c == 39 || rng() % 9 == 0 ? Cell::kOccupied : Cell::kFree);
  DbfParams fp;
  fp.gamma = 3.0;
  fp.patch_cells = 5;
  fp.subcells = 3;
  ScaleBankParams bp;
  bp.min_m_per_cell = 0.2;
  bp.max_m_per_cell = 0.8;
  ScaleBank bank(map, fp, bp, LocalOccupancyParams{128, 5 * 0.4 / 128}, 0.4, {});
  Scan scan;
  for (int i = 0; i < 360; ++i) {
    scan.angles_rad.push_back(static_cast<float>(i * 3.14159265358979 / 180.0));
    scan.ranges_m.push_back(static_cast<float>(1.2 + 0.6 * ((i * 37) % 11) / 10.0));
  }
  const auto& frame = room_frame();
  DepthOccupancy occ(camera(1), 848, 480);
  std::array<DepthRays, 4> rays;
  const std::array<PlacedDepthView, 4> views = quarter_turn_views(occ, frame, rays);
  const Observation obs{mode == 1 ? nullptr : &scan, mode == 0 ? std::span<const PlacedDepthView>{} : views};
  for (auto _ : state) {
    if (mode != 0)
      for (std::size_t k = 0; k < 4; ++k) occ.extract(frame.view(), rays[k]);
    bank.measure(obs);
    bank.reset();  // every iteration the first measurement: all 11 scales and every state scored
    benchmark::DoNotOptimize(bank.marginal().belief(0).data());
  }
  state.counters["layers"] = bank.layers();
}
BENCHMARK(BM_ScaleBankPanoramaMeasure)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The simulator's camera (hal/sim/depth_camera_sim.hpp) over a 6 x 4 m room's map (5 cm pixels),
// the robot 2 m from the far wall. Args: decimation (1: 848 x 480, 4: 212 x 120), and 1 for a
// level camera (one march per image column) or 0 for a micro-radian of pitch, which takes the
// per-pixel march: the baseline in the same run.
void BM_SimDepthCameraRender(benchmark::State& state) {
  const WorldSim world(testing::walled_room(6.0, 4.0), SimParams{}, 1);
  SimDepthCameraParams p;
  p.decimation = static_cast<int>(state.range(0));
  if (state.range(1) == 0) p.mount.pitch_rad = 1e-6;
  SimDepthCamera cam(world, p, 1);
  std::vector<std::uint8_t> z16;
  for (auto _ : state) benchmark::DoNotOptimize(cam.render(Pose2(4.0, 2.0, 0.3), z16).data);
}
BENCHMARK(BM_SimDepthCameraRender)->Args({1, 1})->Args({1, 0})->Args({4, 1})->Args({4, 0})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cmn
