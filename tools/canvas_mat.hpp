#pragma once
// A Canvas (estimators/map_io/image.hpp, RGB) as an OpenCV BGR image, for the tools that go on
// drawing with OpenCV around what the OpenCV-free renderers draw. The io branch adds the same in
// estimators/map_io/photo.hpp (to_mat); one of the two goes when both are merged.

#include <opencv2/core.hpp>

#include "estimators/map_io/image.hpp"

namespace cmn::tools {

// CV_8UC3, BGR, the same size; a copy.
inline cv::Mat canvas_to_bgr(const Canvas& canvas) {
  cv::Mat bgr(canvas.height, canvas.width, CV_8UC3);
  for (int y = 0; y < canvas.height; ++y) {
    auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < canvas.width; ++x) {
      const Rgb c = canvas.at(x, y);
      row[x] = cv::Vec3b(c.b, c.g, c.r);
    }
  }
  return bgr;
}

}  // namespace cmn::tools
