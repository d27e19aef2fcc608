#include "tools/cmn-sim/render.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"

namespace cmn::sim {

namespace {

constexpr int kPanelPx = 300;
const cv::Scalar kTrack(40, 40, 220), kEstimate(0, 140, 255), kGoal(60, 170, 60), kPath(230, 150, 40),
    kTruth(40, 40, 220), kInk(30, 30, 30);

cv::Mat world_image(const WorldMap& w) {
  cv::Mat img(w.height, w.width, CV_8UC3);
  for (int r = 0; r < w.height; ++r)
    for (int c = 0; c < w.width; ++c) {
      const Cell v = w.at(r, c);
      const std::uint8_t g = v == Cell::kFree ? 250 : v == Cell::kOccupied ? 40 : 170;
      img.at<cv::Vec3b>(r, c) = {g, g, g};
    }
  return img;
}

// The world is drawn over the coarse map's extent only (a ROS map is often mostly unknown).
struct WorldPanel {
  cv::Mat base;
  cv::Rect crop;       // world pixels shown
  double scale = 1.0;  // panel px per world px
};

cv::Rect coarse_extent_px(const Scenario& sc) {
  const Eigen::Matrix2d lin = sc.reg.affine.block<2, 2>(0, 0);
  const Eigen::Vector2d off = sc.reg.affine.col(2);
  const Eigen::Matrix2d inv = lin.inverse();
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const double col : {0.0, static_cast<double>(sc.coarse.cols())})
    for (const double row : {0.0, static_cast<double>(sc.coarse.rows())}) {
      const Eigen::Vector2d px = sc.world.pixel_of(inv * (Eigen::Vector2d(col, row) - off));
      x0 = std::min(x0, px.x()), x1 = std::max(x1, px.x());
      y0 = std::min(y0, px.y()), y1 = std::max(y1, px.y());
    }
  const cv::Rect r(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0)),
                   static_cast<int>(std::ceil(x1 - x0)), static_cast<int>(std::ceil(y1 - y0)));
  return r & cv::Rect(0, 0, sc.world.width, sc.world.height);
}

WorldPanel make_world_panel(const Scenario& sc) {
  WorldPanel p;
  p.crop = coarse_extent_px(sc);
  if (p.crop.area() == 0) p.crop = cv::Rect(0, 0, sc.world.width, sc.world.height);
  p.scale = static_cast<double>(kPanelPx) / std::max(p.crop.width, p.crop.height);
  cv::resize(world_image(sc.world)(p.crop), p.base, cv::Size(), p.scale, p.scale, cv::INTER_AREA);
  return p;
}

cv::Point to_panel(const WorldMap& w, const WorldPanel& p, const Eigen::Vector2d& xy) {
  const Eigen::Vector2d px = (w.pixel_of(xy) - Eigen::Vector2d(p.crop.x, p.crop.y)) * p.scale;
  return {static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))};
}

cv::Mat draw_world(const Scenario& sc, const WorldPanel& wp, const std::vector<TrialFrame>& frames,
                   std::size_t upto) {
  cv::Mat img = wp.base.clone();
  for (std::size_t i = 1; i <= upto; ++i)
    cv::line(img, to_panel(sc.world, wp, frames[i - 1].true_pose.position_m),
             to_panel(sc.world, wp, frames[i].true_pose.position_m), kTrack, 1, cv::LINE_AA);
  const Pose2& pose = frames[upto].true_pose;
  const cv::Point c = to_panel(sc.world, wp, pose.position_m);
  const Eigen::Vector2d tip = pose.position_m + 0.6 * Eigen::Vector2d(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
  cv::circle(img, c, 4, kTrack, cv::FILLED, cv::LINE_AA);
  cv::line(img, c, to_panel(sc.world, wp, tip), kTrack, 2, cv::LINE_AA);
  return img;
}

int coarse_cell_px(const CoarseMap& m) { return std::max(2, kPanelPx / std::max(m.rows(), m.cols())); }

cv::Rect cell_rect(CellIndex c, int px) { return {c.col * px, c.row * px, px, px}; }

void draw_heading_arrow(cv::Mat& img, CellIndex c, Heading h, int px, const cv::Scalar& colour) {
  const cv::Point centre(c.col * px + px / 2, c.row * px + px / 2);
  const CellIndex ahead = step(c, h);
  const cv::Point to(ahead.col * px + px / 2, ahead.row * px + px / 2);
  cv::arrowedLine(img, centre, centre + (to - centre) * 1.5, colour, std::max(1, px / 4), cv::LINE_AA, 0, 0.4);
}

cv::Mat draw_coarse(const Scenario& sc, const TrialResult& res, const TrialFrame& f) {
  const int px = coarse_cell_px(sc.coarse);
  cv::Mat img(sc.coarse.rows() * px, sc.coarse.cols() * px, CV_8UC3);
  for (int r = 0; r < sc.coarse.rows(); ++r)
    for (int c = 0; c < sc.coarse.cols(); ++c) {
      const bool free = sc.coarse.at({r, c}) == Cell::kFree;
      cv::rectangle(img, cell_rect({r, c}, px), free ? cv::Scalar(250, 250, 250) : cv::Scalar(60, 60, 60), cv::FILLED);
    }
  for (const CellIndex& c : f.path) cv::rectangle(img, cell_rect(c, px), kPath, cv::FILLED);
  cv::rectangle(img, cell_rect(res.goal, px), kGoal, cv::FILLED);
  cv::rectangle(img, cell_rect(f.decision.estimate.cell, px), kEstimate, cv::FILLED);
  draw_heading_arrow(img, f.decision.estimate.cell, f.decision.estimate.heading, px, kEstimate);
  if (sc.coarse.in_bounds(f.true_cell)) cv::rectangle(img, cell_rect(f.true_cell, px), kTruth, std::max(1, px / 5));
  return img;
}

cv::Mat heat(const std::vector<double>& b, int rows, int cols, double max_p, int px) {
  cv::Mat g(rows, cols, CV_8U);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double v = b[static_cast<std::size_t>(r * cols + c)];
      // Log scale over six decades below the largest mass, so both the peak and the spread show.
      const double t = v > 0 ? std::clamp(1.0 + std::log10(v / max_p) / 6.0, 0.0, 1.0) : 0.0;
      g.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(255 * t);
    }
  cv::Mat colour;
  cv::applyColorMap(g, colour, cv::COLORMAP_INFERNO);
  cv::resize(colour, colour, cv::Size(), px, px, cv::INTER_NEAREST);
  return colour;
}

cv::Mat draw_beliefs(const Scenario& sc, const TrialFrame& f) {
  double max_p = 1e-300;
  for (const auto& layer : f.belief) max_p = std::max(max_p, *std::max_element(layer.begin(), layer.end()));
  const int px = std::max(1, coarse_cell_px(sc.coarse) / 2);
  std::vector<cv::Mat> tiles;
  const char* names[] = {"E", "N", "W", "S"};
  for (std::size_t l = 0; l < f.belief.size(); ++l) {
    cv::Mat t = heat(f.belief[l], sc.coarse.rows(), sc.coarse.cols(), max_p, px);
    cv::copyMakeBorder(t, t, 2, 2, 2, 2, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
    cv::putText(t, names[l % 4], {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    tiles.push_back(t);
  }
  while (tiles.size() < 4) tiles.push_back(cv::Mat::zeros(tiles[0].size(), tiles[0].type()));
  cv::Mat top, bottom, all;
  cv::hconcat(tiles[0], tiles[1], top);
  cv::hconcat(tiles[2], tiles[3], bottom);
  cv::vconcat(top, bottom, all);
  return all;
}

cv::Mat pad_to_height(const cv::Mat& m, int h) {
  cv::Mat out;
  cv::copyMakeBorder(m, out, 0, std::max(0, h - m.rows), 8, 8, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  return out;
}

cv::Mat draw_moment(const Scenario& sc, const TrialResult& res, const WorldPanel& wp,
                    const std::vector<TrialFrame>& frames, std::size_t i) {
  const TrialFrame& f = frames[i];
  std::vector<cv::Mat> panels = {draw_world(sc, wp, frames, i), draw_coarse(sc, res, f), draw_beliefs(sc, f)};
  int h = 0;
  for (const auto& p : panels) h = std::max(h, p.rows);
  cv::Mat row = pad_to_height(panels[0], h);
  for (std::size_t k = 1; k < panels.size(); ++k) cv::hconcat(row, pad_to_height(panels[k], h), row);
  cv::Mat out;
  cv::copyMakeBorder(row, out, 28, 6, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  char text[256];
  std::snprintf(text, sizeof text, "step %d  %s  estimate (%d,%d) %s  p=%.2f   true (%d,%d) %s", f.step,
                nav_mode_name(f.decision.mode), f.decision.estimate.cell.row, f.decision.estimate.cell.col,
                heading_name(f.decision.estimate.heading), f.decision.confidence, f.true_cell.row, f.true_cell.col,
                heading_name(sc.reg.heading_of(f.true_pose.yaw_rad)));
  cv::putText(out, text, {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  return out;
}

}  // namespace

void write_render(const std::filesystem::path& png, const Scenario& sc, const TrialResult& result,
                  const std::vector<TrialFrame>& frames, int moments) {
  if (frames.empty()) throw MapIoError(png, "the trial has no steps to draw");
  const WorldPanel wp = make_world_panel(sc);
  const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(std::max(1, moments)), frames.size());
  cv::Mat strip;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = n == 1 ? frames.size() - 1 : k * (frames.size() - 1) / (n - 1);
    const cv::Mat m = draw_moment(sc, result, wp, frames, i);
    if (strip.empty()) strip = m;
    else {
      cv::Mat mm = m;
      if (mm.cols != strip.cols)
        cv::copyMakeBorder(mm, mm, 0, 0, 0, std::max(0, strip.cols - mm.cols), cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
      cv::vconcat(strip, mm, strip);
    }
  }
  char legend[200];
  std::snprintf(legend, sizeof legend, "%s: red = true track and cell, orange = estimate, blue = path, green = goal",
                result.success() ? "success" : (result.declared_arrival ? "false arrival" : "not arrived"));
  cv::copyMakeBorder(strip, strip, 0, 28, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  cv::putText(strip, legend, {10, strip.rows - 9}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kInk, 1, cv::LINE_AA);
  write_png(png, from_mat(strip));
}

}  // namespace cmn::sim
