// TEMPORARY, to be dropped when image.cpp (the libpng codec, branch io) is merged: the two parts
// of image.hpp that drawing needs, the Canvas constructor and encode_png, here through OpenCV so
// that draw.hpp, render_preview and cmnd's snapshot can be built and tested before then. Nothing
// else on branch draw depends on OpenCV for drawing.

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>

#include "estimators/map_io/image.hpp"

namespace cmn {

Canvas::Canvas(int w, int h, Rgb fill) : width(w), height(h) {
  if (w < 0 || h < 0) throw std::invalid_argument("canvas: " + std::to_string(w) + " x " + std::to_string(h) + " px");
  rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  for (std::size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = fill.r;
    rgb[i + 1] = fill.g;
    rgb[i + 2] = fill.b;
  }
}

std::vector<std::uint8_t> encode_png(const Canvas& canvas) {
  if (canvas.empty()) throw std::invalid_argument("encode_png: the canvas is empty");
  cv::Mat bgr(canvas.height, canvas.width, CV_8UC3);
  for (int y = 0; y < canvas.height; ++y)
    for (int x = 0; x < canvas.width; ++x) {
      const Rgb c = canvas.at(x, y);
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
    }
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", bgr, bytes)) throw std::runtime_error("encode_png: OpenCV's PNG encoder failed");
  return bytes;
}

}  // namespace cmn
