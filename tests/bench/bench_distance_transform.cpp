// estimators/distance_transform.cpp against the OpenCV calls it replaced, in the same run: the
// exact distance transform (a 90 % non-zero mask, like a map's free space) and 8-connected
// labelling (30 % non-zero, many small blobs), on 128 x 128 (a SignedDistanceField of a small
// map) and 1000 x 1000 (a large WorldSim world). Ours is single-threaded and allocates its
// result; OpenCV's rows run with 1 thread and with its default pool (threads = 0), reusing their
// output Mats. Both run only when a map or a world is built, never per tick.

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "estimators/distance_transform.hpp"

namespace cmn {
namespace {

std::vector<std::uint8_t> bench_mask(int side, int non_zero_percent) {
  std::mt19937 rng(static_cast<unsigned>(side));
  std::uniform_int_distribution<int> percent(0, 99);
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(side) * static_cast<std::size_t>(side));
  for (std::uint8_t& m : mask) m = percent(rng) < non_zero_percent ? 255 : 0;
  return mask;
}

cv::Mat as_mat(std::vector<std::uint8_t>& mask, int side) {
  return cv::Mat(side, side, CV_8U, mask.data());
}

// Restores OpenCV's default thread count when a benchmark ends.
class OpenCvThreads {
 public:
  explicit OpenCvThreads(int threads) : saved_(cv::getNumThreads()) {
    if (threads > 0) cv::setNumThreads(threads);
  }
  ~OpenCvThreads() { cv::setNumThreads(saved_); }
  OpenCvThreads(const OpenCvThreads&) = delete;
  OpenCvThreads& operator=(const OpenCvThreads&) = delete;

 private:
  int saved_;
};

void set_counters(benchmark::State& state, int side) {
  state.SetItemsProcessed(state.iterations() * side * side);  // pixels per second
}

// Args: side in pixels.
void BM_DistanceToZero(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const std::vector<std::uint8_t> mask = bench_mask(side, 90);
  for (auto _ : state) {
    std::vector<float> d = distance_to_zero(mask, side, side);
    benchmark::DoNotOptimize(d.data());
  }
  set_counters(state, side);
}
BENCHMARK(BM_DistanceToZero)->Arg(128)->Arg(1000)->Unit(benchmark::kMicrosecond);

// Args: side in pixels, OpenCV threads (0: its default).
void BM_OpenCvDistanceTransform(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const OpenCvThreads threads(static_cast<int>(state.range(1)));
  std::vector<std::uint8_t> mask = bench_mask(side, 90);
  const cv::Mat src = as_mat(mask, side);
  cv::Mat d;
  for (auto _ : state) {
    cv::distanceTransform(src, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    benchmark::DoNotOptimize(d.data);
  }
  set_counters(state, side);
}
BENCHMARK(BM_OpenCvDistanceTransform)
    ->ArgsProduct({{128, 1000}, {1, 0}})
    ->Unit(benchmark::kMicrosecond);

// Args: side in pixels.
void BM_LabelComponents8(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const std::vector<std::uint8_t> mask = bench_mask(side, 30);
  for (auto _ : state) {
    ComponentLabels c = label_components_8(mask, side, side);
    benchmark::DoNotOptimize(c.labels.data());
  }
  set_counters(state, side);
}
BENCHMARK(BM_LabelComponents8)->Arg(128)->Arg(1000)->Unit(benchmark::kMicrosecond);

// Args: side in pixels, OpenCV threads (0: its default).
void BM_OpenCvConnectedComponentsWithStats(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const OpenCvThreads threads(static_cast<int>(state.range(1)));
  std::vector<std::uint8_t> mask = bench_mask(side, 30);
  const cv::Mat src = as_mat(mask, side);
  cv::Mat labels, stats, centroids;
  for (auto _ : state) {
    const int count = cv::connectedComponentsWithStats(src, labels, stats, centroids, 8, CV_32S);
    benchmark::DoNotOptimize(count);
    benchmark::DoNotOptimize(labels.data);
  }
  set_counters(state, side);
}
BENCHMARK(BM_OpenCvConnectedComponentsWithStats)
    ->ArgsProduct({{128, 1000}, {1, 0}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace cmn
