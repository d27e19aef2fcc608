#include "tools/cmn-map/preview_bgr.hpp"

#include "estimators/map_io/image.hpp"
#include "tools/canvas_mat.hpp"

namespace cmn::tools {

cv::Mat render_preview_bgr(const CoarseMap& map, const PreviewParams& params) {
  return canvas_to_bgr(render_preview(map, params));
}

}  // namespace cmn::tools
