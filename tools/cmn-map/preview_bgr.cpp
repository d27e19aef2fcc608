#include "tools/cmn-map/preview_bgr.hpp"

#include "estimators/map_io/image.hpp"
#include "estimators/map_io/photo.hpp"

namespace cmn::tools {

cv::Mat render_preview_bgr(const CoarseMap& map, const PreviewParams& params) {
  return to_mat(render_preview(map, params));
}

}  // namespace cmn::tools
