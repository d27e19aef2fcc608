#pragma once
// A network that maps an RGB panorama to a local occupancy (seed §1.2 and §3.2), run through
// OpenCV's DNN module from an ONNX file. The DNN lives in a plugin, cmn-rgb-dnn.so (package
// cmn-rgb, estimators/rgb/rgb_network.hpp), loaded when a model is opened, so that nothing else
// in cmnd links OpenCV. cmn ships no trained weights: bring a model trained for
// this contract (the thesis's LocalOccNet, exported to ONNX with batch 1 and fixed sizes, opset
// 11-13: docs/perception.md).
//
// The contract (RgbModelContract, the thesis's by default):
//   input  1 x 3 x H x (V*H): V views of H x H pixels side by side, in the order front, right,
//          back, left (the robot's clockwise turn), each resized from the camera's image; RGB;
//          value / 255, then per channel (x - mean) / std (ImageNet's).
//   output 1 x 1 x N x N: p(occupied) (after the network's sigmoid) in the local occupancy's
//          frame (the robot at the centre facing +col, row 0 on its left), N px at
//          output_m_per_px. cmn's grid is 1 = free: it stores 1 - p.
//
// Threads: one owner; OpenCV's forward() is not re-entrant on one Net.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "estimators/local_occupancy.hpp"

namespace cmn {

class RgbModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RgbModelContract {
  int views = 4;
  int view_px = 224;
  int output_px = 128;
  double output_m_per_px = 0.01;  // the thesis's 1.28 m grid
  std::array<float, 3> mean{0.485f, 0.456f, 0.406f};  // R, G, B, of value / 255
  std::array<float, 3> std{0.229f, 0.224f, 0.225f};
};

// One view: 8-bit RGB, row-major, `stride_bytes` apart (>= 3 * width_px).
struct RgbView {
  const std::uint8_t* rgb = nullptr;
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;
};

// Where the plugin is: $CMN_RGB_PLUGIN when set; else <the executable's folder>/../lib/cmn/
// cmn-rgb-dnn.so (the build tree); else the installed one (/usr/lib/<triplet>/cmn). An empty path when none
// exists, with `looked_in` listing where it looked.
std::filesystem::path find_rgb_plugin(std::string& looked_in);

class RgbOccupancyModel {
 public:
  // Loads and checks the model: throws RgbModelError naming the file and what is wrong ("cannot
  // read", "not an ONNX model: ...", "takes input 1x3x224x224; cmn feeds 1x3x224x896 (four 224 x
  // 224 views side by side)", "gives 1x1x64x64, cmn expects 1x1x128x128", the plugin missing or
  // not cmn's, OpenCV's refusal).
  explicit RgbOccupancyModel(const std::filesystem::path& file, const RgbModelContract& contract = {});
  ~RgbOccupancyModel();
  RgbOccupancyModel(const RgbOccupancyModel&) = delete;
  RgbOccupancyModel& operator=(const RgbOccupancyModel&) = delete;

  // The views in contract order into `out` (resized to output_px at output_m_per_px, 1 = free).
  // Throws RgbModelError on a wrong number of views or an empty one, or if the network's output
  // is not the expected size.
  void predict(const RgbView* views, int count, LocalOccupancy& out);

  const RgbModelContract& contract() const { return contract_; }

 private:
  struct Impl;
  RgbModelContract contract_;
  std::filesystem::path file_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cmn
