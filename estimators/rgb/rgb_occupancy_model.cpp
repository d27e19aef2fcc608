#include "estimators/rgb/rgb_occupancy_model.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "estimators/rgb/onnx_io.hpp"

namespace cmn {

struct RgbOccupancyModel::Impl {
  cv::dnn::Net net;
  cv::Mat strip;   // CV_8UC3, view_px x (views * view_px), RGB
  cv::Mat blob;    // 1 x 3 x H x W float
};

namespace {

std::vector<std::int64_t> expected_input(const RgbModelContract& c) {
  return {1, 3, c.view_px, static_cast<std::int64_t>(c.views) * c.view_px};
}

std::vector<std::int64_t> expected_output(const RgbModelContract& c) { return {1, 1, c.output_px, c.output_px}; }

// A declared shape fits when it has the rank and every fixed dimension matches (a dynamic one is
// taken on trust: OpenCV runs it at the size fed).
bool fits(const std::vector<std::int64_t>& declared, const std::vector<std::int64_t>& want) {
  if (declared.size() != want.size()) return false;
  for (std::size_t i = 0; i < want.size(); ++i)
    if (declared[i] >= 0 && declared[i] != want[i]) return false;
  return true;
}

}  // namespace

RgbOccupancyModel::RgbOccupancyModel(const std::filesystem::path& file, const RgbModelContract& contract)
    : contract_(contract), file_(file), impl_(std::make_unique<Impl>()) {
  const std::string name = file.string();
  if (contract.views < 1 || contract.views > 8 || contract.view_px < 8 || contract.view_px > 1024 ||
      contract.output_px < 8 || contract.output_px > 4096 || !(contract.output_m_per_px > 0.0)) {
    throw RgbModelError(name + ": bad contract (views 1..8, view_px 8..1024, output_px 8..4096, m_per_px > 0)");
  }
  for (int ch = 0; ch < 3; ++ch)
    if (!(contract.std[static_cast<std::size_t>(ch)] > 0.0f)) throw RgbModelError(name + ": bad contract (std must be > 0)");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RgbModelError(name + ": cannot read the model file");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) throw RgbModelError(name + ": the model file is empty");
  OnnxGraphIo io;
  try {
    io = read_onnx_io(bytes);
  } catch (const OnnxFormatError& e) {
    throw RgbModelError(name + ": not an ONNX model (" + e.what() + ")");
  }
  const std::string feeds = shape_text(expected_input(contract)) + " (" + std::to_string(contract.views) + " RGB views of " +
                            std::to_string(contract.view_px) + " x " + std::to_string(contract.view_px) +
                            " side by side: front|right|back|left)";
  if (io.inputs.size() != 1) {
    throw RgbModelError(name + ": the model has " + std::to_string(io.inputs.size()) + " inputs; cmn feeds one, " + feeds);
  }
  if (!fits(io.inputs[0].dims, expected_input(contract))) {
    throw RgbModelError(name + ": the model takes input '" + io.inputs[0].name + "' of " + shape_text(io.inputs[0].dims) +
                        "; cmn feeds " + feeds);
  }
  if (io.outputs.size() != 1 || !fits(io.outputs[0].dims, expected_output(contract))) {
    throw RgbModelError(name + ": the model gives " + shape_text(io.outputs[0].dims) + "; cmn expects " +
                        shape_text(expected_output(contract)) + " (p(occupied) of a " + std::to_string(contract.output_px) +
                        " x " + std::to_string(contract.output_px) + " local grid)");
  }
  try {
    impl_->net = cv::dnn::readNetFromONNX(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  } catch (const cv::Exception& e) {
    throw RgbModelError(name + ": OpenCV's DNN cannot load it: " + e.err);
  }
  if (impl_->net.empty()) throw RgbModelError(name + ": OpenCV's DNN loaded no layers");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  impl_->strip.create(contract.view_px, contract.views * contract.view_px, CV_8UC3);
}

RgbOccupancyModel::~RgbOccupancyModel() = default;

void RgbOccupancyModel::predict(const RgbView* views, int count, LocalOccupancy& out) {
  const RgbModelContract& c = contract_;
  const std::string name = file_.string();
  if (count != c.views) {
    throw RgbModelError(name + ": " + std::to_string(count) + " views given, the model takes " + std::to_string(c.views));
  }
  for (int k = 0; k < count; ++k) {
    const RgbView& v = views[k];
    if (v.rgb == nullptr || v.width_px <= 0 || v.height_px <= 0 || v.stride_bytes < 3 * static_cast<std::size_t>(v.width_px)) {
      throw RgbModelError(name + ": view " + std::to_string(k) + " is empty or its stride is short");
    }
    const cv::Mat src(v.height_px, v.width_px, CV_8UC3, const_cast<std::uint8_t*>(v.rgb), v.stride_bytes);
    cv::Mat dst = impl_->strip(cv::Rect(k * c.view_px, 0, c.view_px, c.view_px));
    cv::resize(src, dst, dst.size(), 0.0, 0.0, cv::INTER_AREA);
  }
  // value / 255, then (x - mean) / std per channel, NCHW: blobFromImage has no std, so the mean is
  // taken off there and each channel plane scaled after.
  const cv::Scalar mean(255.0 * c.mean[0], 255.0 * c.mean[1], 255.0 * c.mean[2]);
  cv::dnn::blobFromImage(impl_->strip, impl_->blob, 1.0 / 255.0, cv::Size(), mean, false, false, CV_32F);
  const int plane = c.view_px * c.views * c.view_px;
  float* data = impl_->blob.ptr<float>();
  for (int ch = 0; ch < 3; ++ch) {
    const float inv = 1.0f / c.std[static_cast<std::size_t>(ch)];
    for (int i = 0; i < plane; ++i) data[ch * plane + i] *= inv;
  }
  impl_->net.setInput(impl_->blob);
  cv::Mat result;
  try {
    result = impl_->net.forward();
  } catch (const cv::Exception& e) {
    throw RgbModelError(name + ": the network failed: " + e.err);
  }
  if (result.dims != 4 || result.size[0] != 1 || result.size[1] != 1 || result.size[2] != c.output_px ||
      result.size[3] != c.output_px || result.type() != CV_32F) {
    throw RgbModelError(name + ": the network's output is not 1x1x" + std::to_string(c.output_px) + "x" +
                        std::to_string(c.output_px) + " float");
  }
  out = LocalOccupancy(LocalOccupancyParams{c.output_px, c.output_m_per_px});
  const float* p = result.ptr<float>();
  for (int r = 0; r < c.output_px; ++r)
    for (int col = 0; col < c.output_px; ++col) {
      const float occupied = p[r * c.output_px + col];
      out.set(r, col, std::isfinite(occupied) ? 1.0f - std::clamp(occupied, 0.0f, 1.0f) : kOccupancyUnknown);
    }
}

}  // namespace cmn
