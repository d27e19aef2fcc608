#include "estimators/map_io/render.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>

#include "estimators/map_io/draw.hpp"
#include "estimators/map_io/image.hpp"

namespace cmn {

namespace {

constexpr int kTargetLongSidePx = 800;
constexpr int kMaxCellPx = 64;
constexpr int kMaxPreviewSidePx = 32767;
constexpr int kMinGridCellPx = 4;
constexpr int kLabelEveryCells = 10;
constexpr int kLabelGapPx = 3;  // between a label and the map, and between neighbouring labels

constexpr Rgb kFree{255, 255, 255};
constexpr Rgb kOccupied{40, 40, 40};
constexpr Rgb kUnknown{160, 160, 160};
constexpr Rgb kGrid{200, 200, 200};
constexpr Rgb kMargin{255, 255, 255};
constexpr Rgb kText{0, 0, 0};

constexpr int kLabelScale = 1;

// The box a label's ink takes: numbers have no descenders, so only the font's ascent counts.
struct LabelSize {
  int width = 0;
  int height = 0;
};

LabelSize label_size(const std::string& text) {
  return {text_size(text, kLabelScale).width, kFontAscentPx * kLabelScale};
}

int auto_cell_px(const CoarseMap& map) {
  const int long_side = std::max(map.rows(), map.cols());
  const auto px = static_cast<int>(std::lround(static_cast<double>(kTargetLongSidePx) / long_side));
  return std::clamp(px, 1, kMaxCellPx);
}

// The widest label on an axis of `cells` cells (labels are multiples of the spacing).
LabelSize widest_label(int cells) { return label_size(std::to_string(std::max(cells - 1, 0))); }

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

void fill_cells(Canvas& image, const CoarseMap& map, const PreviewLayout& layout) {
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      const Cell v = map.at({r, c});
      const Rgb colour = v == Cell::kFree ? kFree : v == Cell::kOccupied ? kOccupied : kUnknown;
      const PixelPoint o = layout.cell_origin({r, c});
      fill_rect(image, o.x, o.y, layout.cell_px, layout.cell_px, colour);
    }
  }
}

void draw_grid(Canvas& image, const CoarseMap& map, const PreviewLayout& layout) {
  const PixelPoint top_left = layout.cell_origin({0, 0});
  const PixelPoint past_end = layout.cell_origin({map.rows(), map.cols()});
  for (int c = 1; c < map.cols(); ++c)
    draw_vline(image, layout.cell_origin({0, c}).x, top_left.y, past_end.y - 1, kGrid);
  for (int r = 1; r < map.rows(); ++r)
    draw_hline(image, top_left.x, past_end.x - 1, layout.cell_origin({r, 0}).y, kGrid);
}

// One pixel outside the map on every side.
void draw_frame(Canvas& image, const CoarseMap& map, const PreviewLayout& layout) {
  const PixelPoint top_left = layout.cell_origin({0, 0});
  draw_rect(image, top_left.x - 1, top_left.y - 1, map.cols() * layout.cell_px + 2, map.rows() * layout.cell_px + 2,
            kGrid);
}

// Column numbers above the map, centred on their cell where they fit.
void draw_col_labels(Canvas& image, const CoarseMap& map, const PreviewLayout& layout) {
  const int spacing = col_label_spacing(map, layout.cell_px);
  for (int c = 0; c < map.cols(); c += spacing) {
    const std::string text = std::to_string(c);
    const LabelSize s = label_size(text);
    const int centre_x = layout.cell_centre({0, c}).x;
    const int x = std::clamp(centre_x - s.width / 2, 0, std::max(layout.width_px - s.width, 0));
    draw_text(image, text, x, layout.top_px - kLabelGapPx - s.height, kText, kLabelScale);
  }
}

// Row numbers left of the map, right-aligned and centred on their row where they fit.
void draw_row_labels(Canvas& image, const CoarseMap& map, const PreviewLayout& layout) {
  const int spacing = row_label_spacing(map, layout.cell_px);
  for (int r = 0; r < map.rows(); r += spacing) {
    const std::string text = std::to_string(r);
    const LabelSize s = label_size(text);
    const int centre_y = layout.cell_centre({r, 0}).y;
    const int y = std::clamp(centre_y - s.height / 2, 0, std::max(layout.height_px - s.height, 0));
    draw_text(image, text, layout.left_px - kLabelGapPx - s.width, y, kText, kLabelScale);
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
  if (width > kMaxPreviewSidePx || height > kMaxPreviewSidePx) {
    throw std::invalid_argument("render: the preview would be " + std::to_string(width) + " x " +
                                std::to_string(height) + " px, over " +
                                std::to_string(kMaxPreviewSidePx) + " a side; use a smaller cell_px");
  }
  layout.width_px = static_cast<int>(width);
  layout.height_px = static_cast<int>(height);
  return layout;
}

Canvas render_preview(const CoarseMap& map, const PreviewParams& params) {
  const PreviewLayout layout = preview_layout(map, params);
  Canvas image(layout.width_px, layout.height_px, kMargin);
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
