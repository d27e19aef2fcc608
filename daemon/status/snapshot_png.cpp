#include "daemon/status/snapshot_png.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "estimators/map_io/render.hpp"

namespace cmn::status {

namespace {

constexpr int kTargetPanelPx = 480;
constexpr int kMaxCellPx = 32;
constexpr int kGapPx = 6;
constexpr int kBandPx = 26;        // title / legend / panel label bands
constexpr double kLogDecades = 6;  // the heat map spans this many decades below the peak
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.5;
const cv::Scalar kWhite(255, 255, 255), kInk(30, 30, 30), kOccupied(40, 40, 40), kUnknown(160, 160, 160);

cv::Point cell_centre(const PreviewLayout& layout, CellIndex c) {
  return layout.cell_origin(c) + cv::Point(layout.cell_px / 2, layout.cell_px / 2);
}

cv::Rect inset_cell(const PreviewLayout& layout, CellIndex c, int inset_px) {
  const int side = std::max(1, layout.cell_px - 2 * inset_px);
  return {layout.cell_origin(c) + cv::Point(inset_px, inset_px), cv::Size(side, side)};
}

void draw_path_and_goal(cv::Mat& img, const StatusSnapshot& s, const PreviewLayout& layout) {
  const CoarseMap& map = *s.map;
  for (const CellIndex& c : s.path)
    if (map.in_bounds(c)) cv::rectangle(img, inset_cell(layout, c, layout.cell_px / 4), kSnapshotPathBgr, cv::FILLED);
  if (s.goal && map.in_bounds(*s.goal))
    cv::rectangle(img, inset_cell(layout, *s.goal, layout.cell_px / 8), kSnapshotGoalBgr, cv::FILLED);
}

void draw_estimate(cv::Mat& img, const StatusSnapshot& s, const PreviewLayout& layout) {
  const CoarseMap& map = *s.map;
  const int px = layout.cell_px;
  // The rivals first, as rings, so the estimate's disc stays on top.
  for (std::size_t i = 1; i < s.hypotheses.size(); ++i)
    if (map.in_bounds(s.hypotheses[i].pose.cell))
      cv::circle(img, cell_centre(layout, s.hypotheses[i].pose.cell), std::max(2, px * 3 / 8), kSnapshotEstimateBgr,
                 1, cv::LINE_AA);
  if (!map.in_bounds(s.estimate.cell)) return;
  const cv::Point centre = cell_centre(layout, s.estimate.cell);
  const CellIndex ahead = step(s.estimate.cell, s.estimate.heading);
  const cv::Point tip = centre + (cell_centre(layout, ahead) - centre);
  cv::circle(img, centre, std::max(2, px * 3 / 10), kSnapshotEstimateBgr, cv::FILLED, cv::LINE_AA);
  cv::arrowedLine(img, centre, tip, kSnapshotEstimateBgr, std::max(1, px / 8), cv::LINE_AA, 0, 0.35);
}

cv::Mat map_panel(const StatusSnapshot& s, int cell_px) {
  const PreviewParams params{cell_px, true, true};
  const PreviewLayout layout = preview_layout(*s.map, params);
  cv::Mat img = render_preview(*s.map, params);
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

// Log scale over kLogDecades below the peak, so both the peak and the spread of mass show.
std::uint8_t heat_level(double p, double peak) {
  if (!(p > 0.0) || !(peak > 0.0) || !std::isfinite(p)) return 0;
  const double t = std::clamp(1.0 + std::log10(p / peak) / kLogDecades, 0.0, 1.0);
  return static_cast<std::uint8_t>(std::lround(255.0 * t));
}

cv::Mat heat_panel(const CoarseMap& map, const std::vector<double>& layer, double peak, int cell_px) {
  cv::Mat level(map.rows(), map.cols(), CV_8U);
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c)
      level.at<std::uint8_t>(r, c) = heat_level(layer[static_cast<std::size_t>(r * map.cols() + c)], peak);
  cv::Mat colour;
  cv::applyColorMap(level, colour, cv::COLORMAP_INFERNO);
  // Walls keep their map colour, so the heat reads against the map's shape.
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const Cell v = map.at({r, c});
      if (v == Cell::kFree) continue;
      const cv::Scalar& wall = v == Cell::kOccupied ? kOccupied : kUnknown;
      colour.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<std::uint8_t>(wall[0]), static_cast<std::uint8_t>(wall[1]),
                                             static_cast<std::uint8_t>(wall[2]));
    }
  cv::resize(colour, colour, cv::Size(), cell_px, cell_px, cv::INTER_NEAREST);
  return colour;
}

cv::Mat with_band_above(const cv::Mat& panel, const std::string& label) {
  cv::Mat out;
  cv::copyMakeBorder(panel, out, kBandPx, 0, 0, 0, cv::BORDER_CONSTANT, kWhite);
  cv::putText(out, label, {2, kBandPx - 8}, kFont, kFontScale, kInk, 1, cv::LINE_AA);
  return out;
}

cv::Mat pad_to(const cv::Mat& m, int rows, int cols) {
  cv::Mat out;
  cv::copyMakeBorder(m, out, 0, std::max(0, rows - m.rows), 0, std::max(0, cols - m.cols), cv::BORDER_CONSTANT,
                     kWhite);
  return out;
}

cv::Mat beside(const cv::Mat& left, const cv::Mat& right) {
  const int rows = std::max(left.rows, right.rows);
  cv::Mat l = pad_to(left, rows, left.cols + kGapPx), out;
  cv::hconcat(l, pad_to(right, rows, right.cols), out);
  return out;
}

cv::Mat below(const cv::Mat& top, const cv::Mat& bottom) {
  const int cols = std::max(top.cols, bottom.cols);
  cv::Mat t = pad_to(top, top.rows + kGapPx, cols), out;
  cv::vconcat(t, pad_to(bottom, bottom.rows, cols), out);
  return out;
}

std::string layer_label(std::size_t layer, std::size_t layers) {
  if (layers == 1) return "belief (known heading)";
  static const char* kNames[] = {"E", "N", "W", "S"};
  return std::string("belief ") + kNames[layer % 4];
}

cv::Mat belief_panels(const StatusSnapshot& s, int cell_px) {
  const CoarseMap& map = *s.map;
  const double peak = belief_peak(s.belief);
  std::vector<cv::Mat> tiles;
  for (std::size_t l = 0; l < s.belief.size(); ++l)
    tiles.push_back(with_band_above(heat_panel(map, s.belief[l], peak, cell_px), layer_label(l, s.belief.size())));
  if (tiles.size() == 1) return tiles[0];
  cv::Mat grid;
  for (std::size_t row = 0; row * 2 < tiles.size(); ++row) {
    cv::Mat line = tiles[row * 2];
    if (row * 2 + 1 < tiles.size()) line = beside(line, tiles[row * 2 + 1]);
    grid = grid.empty() ? line : below(grid, line);
  }
  return grid;
}

std::string title_line(const StatusSnapshot& s) {
  char text[200];
  std::snprintf(text, sizeof text, "%s   estimate (%d, %d) %s   p = %.2f   iteration %llu", mode_name(s.mode),
                s.estimate.cell.row, s.estimate.cell.col, heading_name(s.estimate.heading), s.confidence,
                static_cast<unsigned long long>(s.iteration));
  std::string line = text;
  if (s.goal) line += "   goal (" + std::to_string(s.goal->row) + ", " + std::to_string(s.goal->col) + ")";
  if (s.scale.estimated) {
    std::snprintf(text, sizeof text, "   scale %.2f x %.2f m/cell", s.scale.x_m_per_cell, s.scale.y_m_per_cell);
    line += text;
  }
  return line;
}

const char* kLegend = "orange disc = estimate (arrow: heading), rings = rival hypotheses, blue = path, "
                      "green = goal; heat = belief, log scale over 6 decades";

int text_width(const std::string& text) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, kFontScale, 1, &baseline).width;
}

cv::Mat framed(const cv::Mat& body, const std::string& title) {
  const int width = std::max({body.cols, text_width(title), text_width(kLegend)}) + 2 * kGapPx;
  cv::Mat out;
  cv::copyMakeBorder(body, out, kBandPx + kGapPx, kBandPx, kGapPx, width - body.cols - kGapPx, cv::BORDER_CONSTANT,
                     kWhite);
  cv::putText(out, title, {kGapPx, kBandPx - 6}, kFont, kFontScale, kInk, 1, cv::LINE_AA);
  cv::putText(out, kLegend, {kGapPx, out.rows - 8}, kFont, kFontScale, kInk, 1, cv::LINE_AA);
  return out;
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

cv::Mat render_snapshot(const StatusSnapshot& s) {
  check_renderable(s);
  const int cell_px = snapshot_cell_px(*s.map);
  cv::Mat body = with_band_above(map_panel(s, cell_px), "map");
  if (!s.belief.empty()) body = beside(body, belief_panels(s, cell_px));
  return framed(body, title_line(s));
}

std::vector<std::uint8_t> encode_snapshot_png(const StatusSnapshot& s) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", render_snapshot(s), bytes)) throw std::runtime_error("snapshot: PNG encoding failed");
  return bytes;
}

}  // namespace cmn::status
