#include "estimators/map_io/render.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>

namespace cmn {

namespace {

constexpr int kTargetLongSidePx = 800;
constexpr int kMaxCellPx = 64;
constexpr int kMaxImageSidePx = 32767;
constexpr int kMinGridCellPx = 4;
constexpr int kLabelEveryCells = 10;
constexpr int kLabelGapPx = 3;  // between a label and the map, and between neighbouring labels

const cv::Scalar kFreeBgr(255, 255, 255);
const cv::Scalar kOccupiedBgr(40, 40, 40);
const cv::Scalar kUnknownBgr(160, 160, 160);
const cv::Scalar kGridBgr(200, 200, 200);
const cv::Scalar kMarginBgr(255, 255, 255);
const cv::Scalar kTextBgr(0, 0, 0);

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.35;
constexpr int kFontThickness = 1;

cv::Size text_size(const std::string& text) {
  int baseline = 0;
  cv::Size s = cv::getTextSize(text, kFont, kFontScale, kFontThickness, &baseline);
  s.height += baseline;
  return s;
}

int auto_cell_px(const CoarseMap& map) {
  const int long_side = std::max(map.rows(), map.cols());
  const auto px = static_cast<int>(std::lround(static_cast<double>(kTargetLongSidePx) / long_side));
  return std::clamp(px, 1, kMaxCellPx);
}

// The widest label on an axis of `cells` cells (labels are multiples of the spacing).
cv::Size widest_label(int cells) { return text_size(std::to_string(std::max(cells - 1, 0))); }

// Every 10 cells, or the first rounder spacing whose labels do not touch: `extent_px` is the room
// a label needs along the axis.
int label_spacing(int cell_px, int extent_px) {
  constexpr int kSpacings[] = {kLabelEveryCells, 20, 50, 100, 200, 500, 1000, 2000};
  for (const int spacing : kSpacings) {
    if (spacing * cell_px >= extent_px + kLabelGapPx) return spacing;
  }
  return kSpacings[std::size(kSpacings) - 1];
}

int col_label_spacing(const CoarseMap& map, int cell_px) {
  return label_spacing(cell_px, widest_label(map.cols()).width);
}

int row_label_spacing(const CoarseMap& map, int cell_px) {
  return label_spacing(cell_px, widest_label(map.rows()).height);
}

void fill_cells(cv::Mat& image, const CoarseMap& map, const PreviewLayout& layout) {
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      const Cell v = map.at({r, c});
      const cv::Scalar& colour =
          v == Cell::kFree ? kFreeBgr : v == Cell::kOccupied ? kOccupiedBgr : kUnknownBgr;
      image(cv::Rect(layout.cell_origin({r, c}), cv::Size(layout.cell_px, layout.cell_px))) = colour;
    }
  }
}

void draw_grid(cv::Mat& image, const CoarseMap& map, const PreviewLayout& layout) {
  const cv::Point top_left = layout.cell_origin({0, 0});
  const cv::Point bottom_right = layout.cell_origin({map.rows(), map.cols()}) - cv::Point(1, 1);
  for (int c = 1; c < map.cols(); ++c) {
    const int x = layout.cell_origin({0, c}).x;
    cv::line(image, {x, top_left.y}, {x, bottom_right.y}, kGridBgr);
  }
  for (int r = 1; r < map.rows(); ++r) {
    const int y = layout.cell_origin({r, 0}).y;
    cv::line(image, {top_left.x, y}, {bottom_right.x, y}, kGridBgr);
  }
}

void draw_frame(cv::Mat& image, const CoarseMap& map, const PreviewLayout& layout) {
  const cv::Point top_left = layout.cell_origin({0, 0}) - cv::Point(1, 1);
  const cv::Point bottom_right = layout.cell_origin({map.rows(), map.cols()});
  cv::rectangle(image, top_left, bottom_right, kGridBgr);
}

void put_label(cv::Mat& image, const std::string& text, cv::Point baseline_left) {
  cv::putText(image, text, baseline_left, kFont, kFontScale, kTextBgr, kFontThickness, cv::LINE_AA);
}

// Column numbers above the map, centred on their cell where they fit.
void draw_col_labels(cv::Mat& image, const CoarseMap& map, const PreviewLayout& layout) {
  const int spacing = col_label_spacing(map, layout.cell_px);
  for (int c = 0; c < map.cols(); c += spacing) {
    const std::string text = std::to_string(c);
    int baseline = 0;
    const cv::Size s = cv::getTextSize(text, kFont, kFontScale, kFontThickness, &baseline);
    const int centre_x = layout.cell_origin({0, c}).x + layout.cell_px / 2;
    const int x = std::clamp(centre_x - s.width / 2, 0, std::max(layout.size.width - s.width, 0));
    put_label(image, text, {x, layout.top_px - kLabelGapPx - baseline});
  }
}

// Row numbers left of the map, right-aligned and centred on their row where they fit.
void draw_row_labels(cv::Mat& image, const CoarseMap& map, const PreviewLayout& layout) {
  const int spacing = row_label_spacing(map, layout.cell_px);
  for (int r = 0; r < map.rows(); r += spacing) {
    const std::string text = std::to_string(r);
    int baseline = 0;
    const cv::Size s = cv::getTextSize(text, kFont, kFontScale, kFontThickness, &baseline);
    const int centre_y = layout.cell_origin({r, 0}).y + layout.cell_px / 2;
    const int y = std::clamp(centre_y + s.height / 2, s.height, layout.size.height - 1 - baseline);
    put_label(image, text, {layout.left_px - kLabelGapPx - s.width, y});
  }
}

}  // namespace

PreviewLayout preview_layout(const CoarseMap& map, const PreviewParams& params) {
  if (map.empty()) throw std::invalid_argument("render: the map is empty");
  if (params.cell_px < 0 || params.cell_px > kMaxCellPx) {
    throw std::invalid_argument("render: cell_px must be 0 (auto) or 1.." + std::to_string(kMaxCellPx) +
                                ", got " + std::to_string(params.cell_px));
  }
  PreviewLayout layout;
  layout.cell_px = params.cell_px == 0 ? auto_cell_px(map) : params.cell_px;
  if (params.labels) {
    layout.left_px = widest_label(map.rows()).width + 2 * kLabelGapPx;
    layout.top_px = widest_label(map.cols()).height + 2 * kLabelGapPx;
  }
  // With labels, one more pixel right and below holds the frame's far sides.
  const int frame_px = params.labels ? 1 : 0;
  const long width = layout.left_px + static_cast<long>(map.cols()) * layout.cell_px + frame_px;
  const long height = layout.top_px + static_cast<long>(map.rows()) * layout.cell_px + frame_px;
  if (width > kMaxImageSidePx || height > kMaxImageSidePx) {
    throw std::invalid_argument("render: the preview would be " + std::to_string(width) + " x " +
                                std::to_string(height) + " px, over " +
                                std::to_string(kMaxImageSidePx) + " a side; use a smaller cell_px");
  }
  layout.size = cv::Size(static_cast<int>(width), static_cast<int>(height));
  return layout;
}

cv::Mat render_preview(const CoarseMap& map, const PreviewParams& params) {
  const PreviewLayout layout = preview_layout(map, params);
  cv::Mat image(layout.size, CV_8UC3, kMarginBgr);
  fill_cells(image, map, layout);
  if (params.grid && layout.cell_px >= kMinGridCellPx) draw_grid(image, map, layout);
  if (params.labels) {
    draw_frame(image, map, layout);
    draw_col_labels(image, map, layout);
    draw_row_labels(image, map, layout);
  }
  return image;
}

}  // namespace cmn
