// cmn-rgb-dnn.so: the RGB network through OpenCV's DNN (estimators/rgb/rgb_network.hpp). The one
// part of cmnd's code that links OpenCV; packaged apart as cmn-rgb.

#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "estimators/rgb/rgb_network.hpp"

namespace cmn {
namespace {

class DnnNetwork final : public RgbNetwork {
 public:
  DnnNetwork(cv::dnn::Net net, const RgbModelContract& contract)
      : net_(std::move(net)), contract_(contract), strip_(contract.view_px, contract.views * contract.view_px, CV_8UC3) {}

  bool run(const RgbView* views, float* p_occupied, std::string& error) override {
    const RgbModelContract& c = contract_;
    try {
      for (int k = 0; k < c.views; ++k) {
        const RgbView& v = views[k];
        const cv::Mat src(v.height_px, v.width_px, CV_8UC3, const_cast<std::uint8_t*>(v.rgb), v.stride_bytes);
        cv::Mat dst = strip_(cv::Rect(k * c.view_px, 0, c.view_px, c.view_px));
        cv::resize(src, dst, dst.size(), 0.0, 0.0, cv::INTER_AREA);
      }
      // value / 255, then (x - mean) / std per channel, NCHW: blobFromImage has no std, so the
      // mean is taken off there and each channel plane scaled after.
      const cv::Scalar mean(255.0 * c.mean[0], 255.0 * c.mean[1], 255.0 * c.mean[2]);
      cv::dnn::blobFromImage(strip_, blob_, 1.0 / 255.0, cv::Size(), mean, false, false, CV_32F);
      const int plane = c.view_px * c.views * c.view_px;
      float* data = blob_.ptr<float>();
      for (int ch = 0; ch < 3; ++ch) {
        const float inv = 1.0f / c.std[static_cast<std::size_t>(ch)];
        for (int i = 0; i < plane; ++i) data[ch * plane + i] *= inv;
      }
      net_.setInput(blob_);
      const cv::Mat result = net_.forward();
      if (result.dims != 4 || result.size[0] != 1 || result.size[1] != 1 || result.size[2] != c.output_px ||
          result.size[3] != c.output_px || result.type() != CV_32F) {
        error = "the network's output is not 1x1x" + std::to_string(c.output_px) + "x" + std::to_string(c.output_px) +
                " float";
        return false;
      }
      const float* p = result.ptr<float>();
      std::copy(p, p + static_cast<std::ptrdiff_t>(c.output_px) * c.output_px, p_occupied);
      return true;
    } catch (const cv::Exception& e) {
      error = "the network failed: " + e.err;
    } catch (const std::exception& e) {
      error = std::string("the network failed: ") + e.what();
    }
    return false;
  }

 private:
  cv::dnn::Net net_;
  RgbModelContract contract_;
  cv::Mat strip_;  // CV_8UC3, view_px x (views * view_px), RGB
  cv::Mat blob_;   // 1 x 3 x H x W float
};

}  // namespace
}  // namespace cmn

extern "C" cmn::RgbNetwork* cmn_rgb_network_open_v1(const std::uint8_t* onnx, std::size_t size,
                                                    const cmn::RgbModelContract& contract, std::string& error) {
  try {
    cv::dnn::Net net = cv::dnn::readNetFromONNX(reinterpret_cast<const char*>(onnx), size);
    if (net.empty()) {
      error = "OpenCV's DNN loaded no layers";
      return nullptr;
    }
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    return new cmn::DnnNetwork(std::move(net), contract);
  } catch (const cv::Exception& e) {
    error = "OpenCV's DNN cannot load it: " + e.err;
  } catch (const std::exception& e) {
    error = std::string("OpenCV's DNN cannot load it: ") + e.what();
  }
  return nullptr;
}
