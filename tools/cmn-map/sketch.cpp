// cmn-map sketch: a hand-drawn-like coarse map of a ROS world map, with its registration.

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <iostream>
#include <opencv2/core.hpp>
#include <sstream>

#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"
#include "estimators/map_io/render.hpp"
#include "tools/cmn-map/commands.hpp"
#include "tools/cmn-map/preview_bgr.hpp"

namespace cmn::tools {

namespace {

// The sketch (left) beside the map derive makes at the same cell size (right), at one scale.
cv::Mat side_by_side(const CoarseMap& sketch, const CoarseMap& derived) {
  PreviewParams p;
  const int longest = std::max({sketch.rows(), sketch.cols(), derived.rows(), derived.cols()});
  p.cell_px = std::clamp(400 / longest, 2, 16);
  const cv::Mat a = render_preview_bgr(sketch, p), b = render_preview_bgr(derived, p);
  constexpr int kGapPx = 16;
  cv::Mat out(std::max(a.rows, b.rows), a.cols + kGapPx + b.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  a.copyTo(out(cv::Rect(0, 0, a.cols, a.rows)));
  b.copyTo(out(cv::Rect(a.cols + kGapPx, 0, b.cols, b.rows)));
  return out;
}

std::string draws_line(const Sketch& s, const SketchParams& p) {
  const std::array<double, 2> mpc = metres_per_cell(sketch_registration(s));
  std::ostringstream o;
  o.precision(3);
  o << "true " << mpc[0] << " x " << mpc[1] << " m per cell (col x row); stretch " << std::showpos
    << 100.0 * s.draws.stretch_x << "% / " << 100.0 * s.draws.stretch_y << "%, rotation "
    << s.draws.rotation_deg << " deg" << std::noshowpos << ", warp <= " << p.warp_cells << " cell over "
    << p.warp_length_m << " m, " << s.draws.furniture_dropped << " furniture dropped, "
    << s.draws.strokes_thickened << " thick / " << s.draws.strokes_thinned << " thin strokes, "
    << s.draws.cells_flipped << " cells flipped";
  return o.str();
}

void remove_quietly(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::remove(p, ec);
}

}  // namespace

void apply_moderate_preset(SketchParams& p, const SketchGiven& given) {
  if (!given.stretch) p.random_stretch = 0.2;
  if (!given.rotation) p.random_rotation_deg = 2.0;
  if (!given.warp_cells) p.warp_cells = 1.0;
  if (!given.warp_length) p.warp_length_m = 3.0;
  if (!given.drop_furniture) p.drop_furniture = 0.5;
  if (!given.wrong_cells) p.wrong_cells = 3;
}

int run_sketch(const SketchOptions& o) {
  map_file_kind(o.out);  // an unknown output extension fails before any work
  if (!o.preview.empty()) {
    check_output_path(o.preview);
    std::string ext = o.preview.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext != ".png") throw MapIoError(o.preview, "a preview is written as .png only");
  }
  const std::filesystem::path reg_path = o.reg.empty() ? registration_path_for(o.out) : o.reg;
  check_output_path(reg_path);
  const WorldMap world = load_world_map(o.world);
  SketchParams p = o.params;
  p.world_name = o.world.filename().string();
  const Sketch sketch = make_sketch(world, p);

  Registration reg = sketch_registration(sketch);
  reg.world = std::filesystem::absolute(o.world);
  reg.coarse = std::filesystem::absolute(o.out);
  save_coarse_map(sketch.map, o.out);
  bool reg_written = false;
  try {
    write_registration(reg, reg_path);
    reg_written = true;
    if (!o.preview.empty()) {
      DeriveParams dp;
      dp.cell_size_m = p.cell_size_m;
      dp.occupied_fraction = p.occupied_fraction;
      dp.crop_to_known = p.crop_to_known;
      write_png(o.preview, from_mat(side_by_side(sketch.map, derive_coarse_map(world, dp).map)));
    }
  } catch (...) {
    remove_quietly(o.out);  // a sketch without its registration is not what was asked for
    if (reg_written) remove_quietly(reg_path);
    throw;
  }
  std::cerr << "cmn-map: wrote " << o.out.string() << ": " << summary_line(sketch.map) << "; "
            << draws_line(sketch, p) << "\n"
            << "cmn-map: wrote " << reg_path.string() << "\n";
  if (!o.preview.empty()) std::cerr << "cmn-map: wrote " << o.preview.string() << "\n";
  return 0;
}

}  // namespace cmn::tools
