// cmn-map rgb-grid: an RGB panorama network's local occupancy from four saved views (issue 13), the
// way to try a trained model before the robot does (the thesis's run_model_on_saved_pano.py).

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"
#include "estimators/rgb/rgb_occupancy_model.hpp"
#include "tools/cmn-map/commands.hpp"

namespace cmn::tools {

namespace {

// The grid stays one grey channel (write_png writes colour).
void write_grey_png(const std::filesystem::path& path, const cv::Mat& grey) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".png") throw MapIoError(path, "a picture must be written as .png");
  const cv::Mat dense = grey.isContinuous() ? grey : grey.clone();
  write_file_atomically(path, encode_grey_png(dense.cols, dense.rows, std::vector<std::uint8_t>(dense.datastart, dense.dataend)));
}

}  // namespace

int run_rgb_grid(const RgbGridOptions& o) {
  std::unique_ptr<RgbOccupancyModel> model;
  try {
    model = std::make_unique<RgbOccupancyModel>(o.model);
  } catch (const RgbModelError& e) {
    throw UsageError(e.what());
  }
  std::array<cv::Mat, 4> rgb;
  std::array<RgbView, 4> views;
  for (std::size_t k = 0; k < 4; ++k) {
    const cv::Mat in = read_photo(o.views[k]);
    if (in.depth() != CV_8U || (in.channels() != 3 && in.channels() != 1 && in.channels() != 4)) {
      throw UsageError(o.views[k].string() + ": not an 8-bit grey, colour or colour-with-alpha image");
    }
    const int code = in.channels() == 1 ? cv::COLOR_GRAY2RGB : in.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB;
    cv::cvtColor(in, rgb[k], code);
    views[k] = {rgb[k].data, rgb[k].cols, rgb[k].rows, rgb[k].step[0]};
  }
  LocalOccupancy grid;
  try {
    model->predict(views.data(), 4, grid);
  } catch (const RgbModelError& e) {
    throw UsageError(e.what());
  }
  const int n = grid.size_px();
  cv::Mat img(n, n, CV_8UC1);
  double free_px = 0.0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const float v = grid.at(r, c);
      img.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::lround(255.0 * v));
      free_px += v >= 0.5f ? 1.0 : 0.0;
    }
  if (o.scale > 1) cv::resize(img, img, cv::Size(n * o.scale, n * o.scale), 0, 0, cv::INTER_NEAREST);
  write_grey_png(o.out, img);
  std::printf("%s: %d x %d px at %.3f m (robot at the centre facing right; white free), %.1f%% free\n",
              o.out.string().c_str(), n, n, grid.m_per_px(), 100.0 * free_px / (n * n));
  return 0;
}

}  // namespace cmn::tools
