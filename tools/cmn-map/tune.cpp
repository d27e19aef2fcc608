// cmn-map tune: the drawing pipeline with sliders, the result updating live beside the input.

#include <cstdlib>
#include <iostream>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "tools/cmn-map/commands.hpp"
#include "tools/cmn-map/preview_bgr.hpp"

namespace cmn::tools {

namespace {

constexpr const char* kWindow = "cmn-map tune";
constexpr int kPanelHeightPx = 560;
// The photo is tuned on a copy this size: the per-cell ink fractions barely change, and the
// sliders stay responsive. Saving reruns the pipeline on the full image.
constexpr int kTuneLongSidePx = 1600;

bool has_display() {
  const char* x = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (x && *x) || (w && *w);
}

struct Slider {
  const char* name;
  int max;
};
// Positions <-> parameters. Threshold 0 means Otsu; fractions are in tenths of a percent.
constexpr Slider kThreshold{"threshold (0 = Otsu)", 255};
constexpr Slider kCells{"cells across", 400};
constexpr Slider kInvert{"invert", 1};
constexpr Slider kCrop{"find paper + crop", 1};
constexpr Slider kInk{"ink fraction x1000", 1000};
constexpr Slider kSpeck{"min speck cells", 50};
constexpr Slider kRegion{"min region x1000", 200};
constexpr Slider kOutside{"fill outside", 1};
constexpr Slider kBorder{"seal border", 1};

void add_slider(const Slider& s, int value) {
  cv::createTrackbar(s.name, kWindow, nullptr, s.max);
  cv::setTrackbarPos(s.name, kWindow, value);
}

void create_sliders(const DrawingImportParams& p) {
  add_slider(kThreshold, p.threshold.value_or(0));
  add_slider(kCells, p.cells_across);
  add_slider(kInvert, p.invert);
  add_slider(kCrop, p.crop);
  add_slider(kInk, static_cast<int>(p.ink_fraction * 1000));
  add_slider(kSpeck, p.min_speck_cells);
  add_slider(kRegion, static_cast<int>(p.min_region_fraction * 1000));
  add_slider(kOutside, p.fill_outside);
  add_slider(kBorder, p.seal_border);
}

DrawingImportParams read_sliders(DrawingImportParams p) {
  const auto pos = [](const Slider& s) { return cv::getTrackbarPos(s.name, kWindow); };
  const int t = pos(kThreshold);
  p.threshold = t == 0 ? std::nullopt : std::optional<int>(t);
  p.cells_across = std::max(2, pos(kCells));
  p.scale.reset();
  p.invert = pos(kInvert) != 0;
  p.crop = pos(kCrop) != 0;
  p.ink_fraction = std::max(1, pos(kInk)) / 1000.0;
  p.min_speck_cells = pos(kSpeck);
  p.min_region_fraction = pos(kRegion) / 1000.0;
  p.fill_outside = pos(kOutside) != 0;
  p.seal_border = pos(kBorder) != 0;
  return p;
}

cv::Mat fit_height(const cv::Mat& m, int h) {
  cv::Mat out;
  const double f = static_cast<double>(h) / m.rows;
  cv::resize(m, out, cv::Size(), f, f, f < 1.0 ? cv::INTER_AREA : cv::INTER_NEAREST);
  if (out.channels() == 1) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  return out;
}

// Input (with the paper outline found) on the left, the coarse map on the right, a status line.
cv::Mat compose(const cv::Mat& image, const DrawingImportParams& p) {
  DrawingImportStages st;
  cv::Mat right;
  std::string status;
  try {
    const CoarseMap map = import_drawing(image, p, &st);
    right = fit_height(render_preview_bgr(map, PreviewParams{0, map.cols() <= 160, false}), kPanelHeightPx);
    status = summary_line(map);
    for (const auto& n : st.notes) status += "; " + n;
  } catch (const std::exception& e) {
    right = cv::Mat(kPanelHeightPx, kPanelHeightPx, CV_8UC3, cv::Scalar(60, 60, 60));
    status = std::string("no map: ") + e.what();
  }
  cv::Mat left = fit_height(st.grey.empty() ? image : st.grey, kPanelHeightPx);
  if (st.paper_corners.size() == 4) {
    const double f = static_cast<double>(left.rows) / st.grey.rows;
    std::vector<cv::Point> quad;
    for (const auto& c : st.paper_corners) quad.emplace_back(cv::Point2d(c) * f);
    cv::polylines(left, quad, true, cv::Scalar(0, 0, 255), 2);
  }
  cv::Mat panels;
  cv::hconcat(left, right, panels);
  cv::Mat frame(panels.rows + 40, panels.cols, CV_8UC3, cv::Scalar(30, 30, 30));
  panels.copyTo(frame(cv::Rect(0, 0, panels.cols, panels.rows)));
  cv::putText(frame, status + "   [s] save  [q] quit", cv::Point(10, panels.rows + 26),
              cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  return frame;
}

bool same(const DrawingImportParams& a, const DrawingImportParams& b) {
  return a.describe() == b.describe();
}

}  // namespace

int run_tune(const TuneOptions& o) {
  if (!has_display()) {
    throw UsageError("tune needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); use "
                     "`cmn-map convert` with --threshold/--cells-across/... instead");
  }
  const std::filesystem::path out =
      o.out.empty() ? std::filesystem::path(o.in).replace_extension(".cmap") : o.out;
  map_file_kind(out);
  const cv::Mat full = cv::imread(o.in.string(), cv::IMREAD_UNCHANGED);
  if (full.empty()) throw MapIoError(o.in, "not a readable image (unknown format or truncated)");
  cv::Mat image = full;
  const double f = std::min(1.0, static_cast<double>(kTuneLongSidePx) / std::max(full.cols, full.rows));
  if (f < 1.0) cv::resize(full, image, cv::Size(), f, f, cv::INTER_AREA);

  cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE);
  create_sliders(o.drawing);
  DrawingImportParams shown = read_sliders(o.drawing);
  cv::imshow(kWindow, compose(image, shown));
  std::cerr << "cmn-map tune: move the sliders; [s] saves " << out.string() << ", [q] quits\n";
  for (;;) {
    const int key = cv::waitKey(50);
    if (key == 'q' || key == 27) break;
    if (cv::getWindowProperty(kWindow, cv::WND_PROP_VISIBLE) < 1) break;
    const DrawingImportParams now = read_sliders(o.drawing);
    if (!same(now, shown)) {
      shown = now;
      cv::imshow(kWindow, compose(image, shown));
    }
    if (key == 's') {
      try {
        CoarseMap map = import_drawing(full, shown);
        map.metadata().source = o.in.filename().string();
        save_coarse_map(map, out);
        std::cerr << "cmn-map tune: saved " << out.string() << ": " << summary_line(map) << "\n";
      } catch (const std::exception& e) {
        std::cerr << "cmn-map tune: not saved: " << e.what() << "\n";
      }
    }
  }
  cv::destroyAllWindows();
  return 0;
}

}  // namespace cmn::tools
