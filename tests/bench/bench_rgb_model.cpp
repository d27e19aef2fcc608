// The RGB panorama network (issue 13) through OpenCV's DNN: a LocalOccNet-shaped model (the
// thesis's: a ResNet-18 trunk, two fully connected layers, four transposed convolutions; 16.6 M
// random weights, 64 MB) on a 1 x 3 x 224 x 896 panorama, one prediction per iteration, with the
// resize and normalisation of four 640 x 480 views. The baseline in the same run is a model that
// only crops and squashes its input: the adapter's own cost. Threads: OpenCV's pool, set to 1 and
// 2 (the arg). The models are written by tests/support/make_onnx_model.py (python3-onnx) first.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "estimators/rgb/rgb_occupancy_model.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;

fs::path make_model(const std::string& kind) {
  const fs::path out = fs::temp_directory_path() / ("cmn_bench_" + kind + ".onnx");
  if (!fs::exists(out)) {
    const std::string cmd = "/usr/bin/python3 " + (fs::path(CMN_SOURCE_DIR) / "tests/support/make_onnx_model.py").string() +
                            " " + kind + " " + out.string();
    if (std::system(cmd.c_str()) != 0) return {};
  }
  return out;
}

void run(benchmark::State& state, const std::string& kind) {
  const fs::path file = make_model(kind);
  if (file.empty()) {
    state.SkipWithError("python3-onnx could not write the model (tools/setup.sh installs it)");
    return;
  }
  cv::setNumThreads(static_cast<int>(state.range(0)));
  std::unique_ptr<RgbOccupancyModel> loaded;
  try {
    loaded = std::make_unique<RgbOccupancyModel>(file);
  } catch (const RgbModelError& e) {
    state.SkipWithError(e.what());
    return;
  }
  RgbOccupancyModel& model = *loaded;
  std::vector<std::vector<std::uint8_t>> pixels(4, std::vector<std::uint8_t>(640 * 480 * 3));
  std::vector<RgbView> views;
  for (std::size_t k = 0; k < pixels.size(); ++k) {
    for (std::size_t i = 0; i < pixels[k].size(); ++i) pixels[k][i] = static_cast<std::uint8_t>((i * 7 + k * 31) % 251);
    views.push_back({pixels[k].data(), 640, 480, 640 * 3});
  }
  LocalOccupancy grid;
  for (auto _ : state) {
    model.predict(views.data(), 4, grid);
    benchmark::DoNotOptimize(grid.data().data());
  }
}

void BM_RgbModelLocalOccNet(benchmark::State& state) { run(state, "localoccnet"); }
void BM_RgbModelCropOnly(benchmark::State& state) { run(state, "crop"); }
BENCHMARK(BM_RgbModelLocalOccNet)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RgbModelCropOnly)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cmn
