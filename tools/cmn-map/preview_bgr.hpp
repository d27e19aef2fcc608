#pragma once
// render_preview as an OpenCV BGR image, for the subcommands that compose and write it with
// OpenCV. In a file of its own because a source file cannot include both image.hpp (where
// render_preview's Canvas is) and image_file.hpp (which inspect, sketch and convert still use to
// read and write images): their read_image functions clash until issue 14 retires image_file.hpp.

#include <opencv2/core.hpp>

#include "estimators/map_io/render.hpp"

namespace cmn::tools {

cv::Mat render_preview_bgr(const CoarseMap& map, const PreviewParams& params = {});

}  // namespace cmn::tools
