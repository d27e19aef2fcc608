#include "daemon/status/snapshot_png.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "estimators/map_io/draw.hpp"
#include "estimators/map_io/render.hpp"

namespace cmn::status {

namespace {

constexpr int kTargetPanelPx = 480;
constexpr int kMaxCellPx = 32;
constexpr int kGapPx = 6;
constexpr double kLogDecades = 6;  // the heat map spans this many decades below the peak
constexpr int kTextScale = 2;      // the built-in 5 x 7 font at 10 x 14 px
constexpr int kLineGapPx = 6;      // between lines of the title or the legend
constexpr int kBandPx = kFontHeightPx * kTextScale + 8;  // a panel's label above it
constexpr Rgb kWhite{255, 255, 255}, kInk{30, 30, 30}, kOccupied{40, 40, 40}, kUnknown{160, 160, 160};

// A square inset_px inside the cell on every side (at least 1 px).
void fill_inset_cell(Canvas& img, const PreviewLayout& layout, CellIndex c, int inset_px, Rgb colour) {
  const PixelPoint o = layout.cell_origin(c);
  const int side = std::max(1, layout.cell_px - 2 * inset_px);
  fill_rect(img, o.x + inset_px, o.y + inset_px, side, side, colour);
}

void draw_path_and_goal(Canvas& img, const StatusSnapshot& s, const PreviewLayout& layout) {
  const CoarseMap& map = *s.map;
  for (const CellIndex& c : s.path)
    if (map.in_bounds(c)) fill_inset_cell(img, layout, c, layout.cell_px / 4, kSnapshotPathRgb);
  if (s.goal && map.in_bounds(*s.goal)) fill_inset_cell(img, layout, *s.goal, layout.cell_px / 8, kSnapshotGoalRgb);
}

void draw_estimate(Canvas& img, const StatusSnapshot& s, const PreviewLayout& layout) {
  const CoarseMap& map = *s.map;
  const int px = layout.cell_px;
  // The rivals first, as rings, so the estimate's disc stays on top.
  for (std::size_t i = 1; i < s.hypotheses.size(); ++i)
    if (map.in_bounds(s.hypotheses[i].pose.cell)) {
      const PixelPoint c = layout.cell_centre(s.hypotheses[i].pose.cell);
      draw_circle(img, c.x, c.y, std::max(2, px * 3 / 8), kSnapshotEstimateRgb);
    }
  if (!map.in_bounds(s.estimate.cell)) return;
  const PixelPoint centre = layout.cell_centre(s.estimate.cell);
  // The arrow ends at the centre of the cell ahead, also when that cell is off the map.
  const PixelPoint tip = layout.cell_centre(step(s.estimate.cell, s.estimate.heading));
  fill_disc(img, centre.x, centre.y, std::max(2, px * 3 / 10), kSnapshotEstimateRgb);
  draw_arrow(img, centre.x, centre.y, tip.x, tip.y, kSnapshotEstimateRgb, std::max(1, px / 8), 0.35);
}

Canvas map_panel(const StatusSnapshot& s, int cell_px) {
  const PreviewParams params{cell_px, true, true};
  const PreviewLayout layout = preview_layout(*s.map, params);
  Canvas img = render_preview(*s.map, params);
  draw_path_and_goal(img, s, layout);
  draw_estimate(img, s, layout);
  return img;
}

double belief_peak(const std::vector<std::vector<double>>& layers) {
  double peak = 0.0;
  for (const auto& layer : layers)
    for (const double p : layer)
      if (std::isfinite(p)) peak = std::max(peak, p);
  return peak;
}

// Log scale over kLogDecades below the peak, so both the peak and the spread of mass show: 0 for
// no mass (or a peak of none), 1 at the peak.
double heat(double p, double peak) {
  if (!(p > 0.0) || !(peak > 0.0) || !std::isfinite(p)) return 0.0;
  return std::clamp(1.0 + std::log10(p / peak) / kLogDecades, 0.0, 1.0);
}

Canvas heat_panel(const CoarseMap& map, const std::vector<double>& layer, double peak, int cell_px) {
  Canvas cells(map.cols(), map.rows());
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      // Walls keep their map colour, so the heat reads against the map's shape.
      const Cell v = map.at({r, c});
      const double p = layer[static_cast<std::size_t>(r * map.cols() + c)];
      cells.set(c, r, v == Cell::kFree ? inferno(heat(p, peak)) : v == Cell::kOccupied ? kOccupied : kUnknown);
    }
  return scale_up(cells, cell_px);
}

// A band above the panel holding its label, the whole as wide as the wider of the two.
Canvas with_band_above(const Canvas& panel, const std::string& label) {
  const TextSize t = text_size(label, kTextScale);
  Canvas out = pad(panel, kBandPx, 0, 0, std::max(0, t.width + 2 - panel.width), kWhite);
  draw_text(out, label, 2, (kBandPx - t.height) / 2, kInk, kTextScale);
  return out;
}

std::string layer_label(std::size_t layer, std::size_t layers) {
  if (layers == 1) return "belief (known heading)";
  static const char* kNames[] = {"E", "N", "W", "S"};
  return std::string("belief ") + kNames[layer % 4];
}

Canvas belief_panels(const StatusSnapshot& s, int cell_px) {
  const CoarseMap& map = *s.map;
  const double peak = belief_peak(s.belief);
  Canvas grid;
  for (std::size_t row = 0; row * 2 < s.belief.size(); ++row) {
    Canvas line;
    for (std::size_t l = row * 2; l < std::min(row * 2 + 2, s.belief.size()); ++l)
      line = beside(line, with_band_above(heat_panel(map, s.belief[l], peak, cell_px), layer_label(l, s.belief.size())),
                    kGapPx, kWhite);
    grid = below(grid, line, kGapPx, kWhite);
  }
  return grid;
}

std::vector<std::string> title_items(const StatusSnapshot& s) {
  char text[200];
  std::vector<std::string> items{mode_name(s.mode)};
  std::snprintf(text, sizeof text, "estimate (%d, %d) %s", s.estimate.cell.row, s.estimate.cell.col,
                heading_name(s.estimate.heading));
  items.emplace_back(text);
  std::snprintf(text, sizeof text, "p = %.2f", s.confidence);
  items.emplace_back(text);
  items.push_back("iteration " + std::to_string(s.iteration));
  if (s.goal) items.push_back("goal (" + std::to_string(s.goal->row) + ", " + std::to_string(s.goal->col) + ")");
  if (s.scale.estimated) {
    std::snprintf(text, sizeof text, "scale %.2f x %.2f m/cell", s.scale.x_m_per_cell, s.scale.y_m_per_cell);
    items.emplace_back(text);
  }
  return items;
}

const std::vector<std::string> kLegendItems{"orange disc = estimate (arrow: heading)", "rings = rival hypotheses",
                                            "blue = path", "green = goal",
                                            "heat = belief, log scale over 6 decades"};

// The items in as few lines as fit `width_px`, three spaces apart, in their order.
std::vector<std::string> flow(const std::vector<std::string>& items, int width_px) {
  std::vector<std::string> lines;
  for (const std::string& item : items) {
    if (!lines.empty() && text_size(lines.back() + "   " + item, kTextScale).width <= width_px)
      lines.back() += "   " + item;
    else
      lines.push_back(item);
  }
  return lines;
}

Canvas text_block(const std::vector<std::string>& lines, int width_px) {
  const int line_px = kFontHeightPx * kTextScale;
  const int n = static_cast<int>(lines.size());
  Canvas out(width_px, n * line_px + std::max(0, n - 1) * kLineGapPx, kWhite);
  for (int i = 0; i < n; ++i)
    draw_text(out, lines[static_cast<std::size_t>(i)], 0, i * (line_px + kLineGapPx), kInk, kTextScale);
  return out;
}

int widest(const std::vector<std::string>& items) {
  int w = 0;
  for (const std::string& item : items) w = std::max(w, text_size(item, kTextScale).width);
  return w;
}

// The title above the panels and the legend below them, wrapped to the panels' width (or the
// widest item's, if wider), in a white margin.
Canvas framed(const Canvas& body, const StatusSnapshot& s) {
  const std::vector<std::string> items = title_items(s);
  const int width = std::max({body.width, widest(items), widest(kLegendItems)});
  const Canvas title = text_block(flow(items, width), width);
  const Canvas legend = text_block(flow(kLegendItems, width), width);
  return pad(below(below(title, body, kGapPx + 2, kWhite), legend, kGapPx + 2, kWhite), kGapPx, kGapPx, kGapPx,
             kGapPx, kWhite);
}

void check_renderable(const StatusSnapshot& s) {
  if (!s.map || s.map->empty()) throw std::invalid_argument("snapshot: the daemon has no map yet");
  const auto cells = static_cast<std::size_t>(s.map->rows()) * static_cast<std::size_t>(s.map->cols());
  for (std::size_t l = 0; l < s.belief.size(); ++l)
    if (s.belief[l].size() != cells)
      throw std::invalid_argument("snapshot: belief layer " + std::to_string(l) + " has " +
                                  std::to_string(s.belief[l].size()) + " cells, the map " + std::to_string(cells));
}

}  // namespace

int snapshot_cell_px(const CoarseMap& map) {
  return std::clamp(kTargetPanelPx / std::max(map.rows(), map.cols()), 1, kMaxCellPx);
}

Canvas render_snapshot(const StatusSnapshot& s) {
  check_renderable(s);
  const int cell_px = snapshot_cell_px(*s.map);
  Canvas body = with_band_above(map_panel(s, cell_px), "map");
  if (!s.belief.empty()) body = beside(body, belief_panels(s, cell_px), kGapPx, kWhite);
  return framed(body, s);
}

std::vector<std::uint8_t> encode_snapshot_png(const StatusSnapshot& s) { return encode_png(render_snapshot(s)); }

}  // namespace cmn::status
