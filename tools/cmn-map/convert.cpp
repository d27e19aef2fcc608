// cmn-map convert and cmn-map derive.

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"
#include "estimators/map_io/render.hpp"
#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"
#include "tools/cmn-map/commands.hpp"

namespace cmn::tools {

namespace {

// An image this small is taken to be a coarse map already (one pixel per cell), unless a
// granularity is asked for: downscaling a 50x30 GIMP drawing further would ruin it.
constexpr int kAsIsMaxSidePx = 256;

void write_stages(const std::filesystem::path& dir, const DrawingImportStages& st,
                  const CoarseMap& map) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw MapIoError(dir, "cannot create the stages folder: " + ec.message());
  const auto fit = [](const cv::Mat& m) {
    const double f = std::min(1.0, 1600.0 / std::max(m.cols, m.rows));
    cv::Mat out;
    cv::resize(m, out, cv::Size(), f, f, cv::INTER_AREA);
    return out;
  };
  cv::Mat grey = fit(st.grey);
  cv::cvtColor(grey, grey, cv::COLOR_GRAY2BGR);
  if (st.paper_corners.size() == 4) {
    const double f = static_cast<double>(grey.cols) / st.grey.cols;
    std::vector<cv::Point> quad;
    for (const auto& p : st.paper_corners) quad.emplace_back(cv::Point2d(p) * f);
    cv::polylines(grey, quad, true, cv::Scalar(0, 0, 255), 3);
  }
  write_png(dir / "1-input.png", from_mat(grey));
  write_png(dir / "2-rectified.png", from_mat(fit(st.rectified)));
  cv::Mat ink_on_white;
  cv::bitwise_not(fit(st.ink), ink_on_white);  // as drawn: ink dark on white
  write_png(dir / "3-ink.png", from_mat(ink_on_white));
  write_png(dir / "4-coarse.png", render_preview(map));
}

// Photos and scans are read with OpenCV (JPEG, BMP, ... besides the PNG and PGM that cmnd reads);
// one taken as-is is classified as load_coarse_map classifies an image file.
CoarseMap convert_image(const ConvertOptions& o) {
  const cv::Mat image = read_photo(o.in);
  if (o.as_is) return coarse_map_from_image(to_image(image), o.in);
  if (!o.granularity_given && std::max(image.cols, image.rows) <= kAsIsMaxSidePx) {
    std::cerr << "cmn-map: note: " << o.in.string() << " is " << image.cols << "x" << image.rows
              << " px, taken as a coarse map one pixel per cell (give --cells-across to run "
                 "the drawing pipeline)\n";
    return coarse_map_from_image(to_image(image), o.in);
  }
  DrawingImportStages st;
  CoarseMap map = import_drawing_file(o.in, image, o.drawing, &st);
  for (const auto& n : st.notes) std::cerr << "cmn-map: note: " << n << "\n";
  if (!o.stages_dir.empty()) write_stages(o.stages_dir, st, map);
  return map;
}

CoarseMap convert_world(const ConvertOptions& o) {
  if (!o.world_cell_size_m) return load_coarse_map(o.in);
  DeriveParams p;
  p.cell_size_m = *o.world_cell_size_m;
  p.occupied_fraction = o.occupied_fraction;
  p.world_name = o.in.filename().string();
  return derive_coarse_map(load_world_map(o.in), p).map;
}

void remove_quietly(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::remove(p, ec);
}

}  // namespace

std::string summary_line(const CoarseMap& map) {
  const FreeComponents fc = free_components(map);
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << map.rows() << " rows x " << map.cols() << " cols, "
    << 100.0 * map.free_fraction() << "% free, " << fc.count() << " free region"
    << (fc.count() == 1 ? "" : "s");
  if (map.has_unknown()) s << ", " << map.count(Cell::kUnknown) << " unknown cells";
  return s.str();
}

std::filesystem::path registration_path_for(const std::filesystem::path& coarse_out) {
  return coarse_out.parent_path() / (coarse_out.stem().string() + ".reg.yaml");
}

int run_convert(const ConvertOptions& o) {
  map_file_kind(o.out);  // an unknown output extension fails before any work
  CoarseMap map;
  switch (map_file_kind(o.in)) {
    case MapFileKind::kCmap: map = load_coarse_map(o.in); break;
    case MapFileKind::kRosYaml: map = convert_world(o); break;
    case MapFileKind::kImage: map = convert_image(o); break;
  }
  if (o.drawing.nominal_cell_size_m) map.metadata().nominal_cell_size_m = o.drawing.nominal_cell_size_m;
  // Whatever the input, a map without a free cell is of no use to a robot: refuse to write it.
  if (map.count(Cell::kFree) == 0) throw MapIoError(o.in, "the map has no free cell");
  save_coarse_map(map, o.out);
  std::cerr << "cmn-map: wrote " << o.out.string() << ": " << summary_line(map) << "\n";
  return 0;
}

int run_derive(const DeriveOptions& o) {
  map_file_kind(o.out);
  const WorldMap world = load_world_map(o.world);
  DeriveParams p = o.params;
  p.world_name = o.world.filename().string();
  const DerivedMap derived = derive_coarse_map(world, p);

  Registration reg;
  reg.world = std::filesystem::absolute(o.world);
  reg.coarse = std::filesystem::absolute(o.out);
  reg.affine = derived.affine;
  const std::filesystem::path reg_path = registration_path_for(o.out);
  save_coarse_map(derived.map, o.out);
  try {
    write_registration(reg, reg_path);
  } catch (...) {
    remove_quietly(o.out);  // a coarse map without its registration is not what was asked for
    throw;
  }
  std::cerr << "cmn-map: wrote " << o.out.string() << ": " << summary_line(derived.map) << " at "
            << o.params.cell_size_m << " m per cell\n"
            << "cmn-map: wrote " << reg_path.string() << "\n";
  return 0;
}

}  // namespace cmn::tools
