#include "estimators/map_io/drawing_import.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"

namespace cmn {

namespace {

constexpr int kPaperSearchLongSidePx = 1024;  // paper is found on a small copy: fast, and blur-free
constexpr int kWorkLongSidePx = 2048;         // ink is found at this resolution at most
constexpr float kPaperInset = 0.01f;          // fraction of the paper's half-size dropped at its edge

void validate(const DrawingImportParams& p) {
  if (p.threshold && (*p.threshold < 0 || *p.threshold > 255))
    throw std::invalid_argument("threshold must be in 0..255");
  if (p.adaptive && (p.adaptive_block_px < 3 || p.adaptive_block_px % 2 == 0))
    throw std::invalid_argument("adaptive block size must be an odd number >= 3");
  if (p.scale) {
    if (!(*p.scale > 0.0) || !std::isfinite(*p.scale))
      throw std::invalid_argument("scale must be a positive number");
  } else if (p.cells_across < 2 || p.cells_across > CoarseMap::kMaxSideCells) {
    throw std::invalid_argument("cells across must be in 2.." +
                                std::to_string(CoarseMap::kMaxSideCells));
  }
  if (!(p.ink_fraction > 0.0 && p.ink_fraction <= 1.0))
    throw std::invalid_argument("ink fraction must be in (0, 1]");
  if (p.min_speck_cells < 0)
    throw std::invalid_argument("clean-up sizes must be >= 0");
  if (!(p.min_region_fraction >= 0.0 && p.min_region_fraction < 1.0))
    throw std::invalid_argument("min region fraction must be in [0, 1)");
  if (p.nominal_cell_size_m && !(*p.nominal_cell_size_m > 0.0))
    throw std::invalid_argument("nominal cell size must be > 0");
}

// 8-bit grey with transparent pixels white (a PNG may mark white as transparent, seed §2.4).
cv::Mat to_grey(const cv::Mat& image) {
  cv::Mat src = image;
  if (src.depth() == CV_16U) src.convertTo(src, CV_8U, 1.0 / 257.0);
  else if (src.depth() != CV_8U) src.convertTo(src, CV_8U);
  cv::Mat grey;
  switch (src.channels()) {
    case 1: grey = src.clone(); break;
    case 3: cv::cvtColor(src, grey, cv::COLOR_BGR2GRAY); break;
    case 4: {
      cv::cvtColor(src, grey, cv::COLOR_BGRA2GRAY);
      std::vector<cv::Mat> planes;
      cv::split(src, planes);
      grey.setTo(255, planes[3] == 0);
      break;
    }
    default: throw std::runtime_error("image has " + std::to_string(src.channels()) + " channels");
  }
  return grey;
}

double resize_factor(const cv::Size& s, int long_side_px) {
  return std::min(1.0, static_cast<double>(long_side_px) / std::max(s.width, s.height));
}

// The paper: the convex hull of the photo's large bright regions. Ink splits the sheet into many
// bright pieces (the room inside the walls, the margins), but a sheet is convex, so their hull is
// the sheet, and the darker table around it stays out. Returns the hull filled, on the small copy.
cv::Mat find_paper_mask(const cv::Mat& small_grey) {
  cv::Mat blurred, bright;
  cv::GaussianBlur(small_grey, blurred, cv::Size(5, 5), 0);
  cv::threshold(blurred, bright, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  // The opening cuts thin bright bridges (a lit table edge touching the sheet) off the paper.
  cv::morphologyEx(bright, bright, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bright, labels, stats, centroids, 8, CV_32S);
  const double min_area = 0.01 * static_cast<double>(small_grey.total());
  std::vector<cv::Point> points;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) {
      const int l = labels.at<int>(r, c);
      if (l > 0 && l < n && stats.at<int>(l, cv::CC_STAT_AREA) >= min_area) points.emplace_back(c, r);
    }
  cv::Mat mask = cv::Mat::zeros(small_grey.size(), CV_8U);
  if (points.empty()) return mask;
  std::vector<cv::Point> hull;
  cv::convexHull(points, hull);
  cv::fillConvexPoly(mask, hull, 255);
  return mask;
}

// Four corners (tl, tr, br, bl) of the paper from its mask's convex hull, or none when the
// region is not a plausible sheet (small, or far from a quadrilateral).
std::vector<cv::Point2f> paper_quad(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  if (contours.empty()) return {};
  std::vector<cv::Point> hull;
  cv::convexHull(contours[0], hull);
  const double hull_area = cv::contourArea(hull);
  if (hull_area < 0.2 * static_cast<double>(mask.total())) return {};
  std::vector<cv::Point> quad;
  const double perimeter = cv::arcLength(hull, true);
  for (double eps = 0.01; eps < 0.2 && quad.size() != 4; eps += 0.005) {
    cv::approxPolyDP(hull, quad, eps * perimeter, true);
  }
  if (quad.size() != 4 || !cv::isContourConvex(quad)) return {};
  if (cv::contourArea(quad) < 0.9 * hull_area || cv::contourArea(quad) > 1.1 * hull_area) return {};
  // Order: top-left has the smallest x+y, bottom-right the largest; top-right the smallest y-x.
  std::vector<cv::Point2f> pts(quad.begin(), quad.end());
  std::vector<cv::Point2f> ordered(4);
  auto by = [&](auto key) {
    return *std::min_element(pts.begin(), pts.end(),
                             [&](auto& a, auto& b) { return key(a) < key(b); });
  };
  ordered[0] = by([](const cv::Point2f& p) { return p.x + p.y; });
  ordered[1] = by([](const cv::Point2f& p) { return p.y - p.x; });
  ordered[2] = by([](const cv::Point2f& p) { return -(p.x + p.y); });
  ordered[3] = by([](const cv::Point2f& p) { return p.x - p.y; });
  return ordered;
}

struct Paper {
  cv::Mat grey;   // rectified paper, grey
  cv::Mat mask;   // 255 where the rectified image shows the paper (not the table)
};

Paper rectify_paper(const cv::Mat& grey, DrawingImportStages* stages) {
  const double f = resize_factor(grey.size(), kPaperSearchLongSidePx);
  cv::Mat small;
  cv::resize(grey, small, cv::Size(), f, f, cv::INTER_AREA);
  const cv::Mat small_mask = find_paper_mask(small);
  std::vector<cv::Point2f> quad = paper_quad(small_mask);
  cv::Mat full_mask;
  cv::resize(small_mask, full_mask, grey.size(), 0, 0, cv::INTER_NEAREST);
  if (quad.empty()) {
    // No sheet edge to rectify against: keep the image's geometry, mask to the bright region.
    return {grey, full_mask};
  }
  for (auto& p : quad) p *= static_cast<float>(1.0 / f);
  // Pull the corners in a little: the fitted outline wanders a few pixels onto the table, and a
  // sliver of table along an edge would read as a drawn line.
  const cv::Point2f centre = 0.25f * (quad[0] + quad[1] + quad[2] + quad[3]);
  for (auto& p : quad) p = centre + (1.0f - kPaperInset) * (p - centre);
  if (stages) stages->paper_corners = quad;
  const auto dist = [](cv::Point2f a, cv::Point2f b) { return std::hypot(a.x - b.x, a.y - b.y); };
  const double w = std::max(dist(quad[0], quad[1]), dist(quad[3], quad[2]));
  const double h = std::max(dist(quad[0], quad[3]), dist(quad[1], quad[2]));
  const double g = resize_factor(cv::Size(static_cast<int>(w), static_cast<int>(h)), kWorkLongSidePx);
  const cv::Size out(std::max(1, static_cast<int>(w * g)), std::max(1, static_cast<int>(h * g)));
  const std::vector<cv::Point2f> dst = {
      {0.f, 0.f}, {static_cast<float>(out.width), 0.f},
      {static_cast<float>(out.width), static_cast<float>(out.height)},
      {0.f, static_cast<float>(out.height)}};
  const cv::Mat h_mat = cv::getPerspectiveTransform(quad, dst);
  Paper paper;
  cv::warpPerspective(grey, paper.grey, h_mat, out, cv::INTER_AREA, cv::BORDER_REPLICATE);
  cv::warpPerspective(full_mask, paper.mask, h_mat, out, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  return paper;
}

// 255 = ink, on the paper only.
cv::Mat find_ink(const Paper& paper, const DrawingImportParams& p) {
  cv::Mat ink;
  if (p.adaptive) {
    const int block = p.adaptive_block_px | 1;
    cv::adaptiveThreshold(paper.grey, ink, 255, cv::ADAPTIVE_THRESH_MEAN_C,
                          p.invert ? cv::THRESH_BINARY : cv::THRESH_BINARY_INV, block,
                          p.invert ? -p.adaptive_offset : p.adaptive_offset);
  } else {
    double t = 0.0;
    if (p.threshold) {
      t = *p.threshold;
    } else {
      // Otsu over the paper's pixels only, so the table around it does not pull the threshold.
      std::vector<std::uint8_t> values;
      values.reserve(paper.grey.total());
      for (int r = 0; r < paper.grey.rows; ++r)
        for (int c = 0; c < paper.grey.cols; ++c)
          if (paper.mask.at<std::uint8_t>(r, c)) values.push_back(paper.grey.at<std::uint8_t>(r, c));
      if (values.empty()) throw std::runtime_error("no paper found in the image");
      cv::Mat column(static_cast<int>(values.size()), 1, CV_8U, values.data());
      cv::Mat dummy;
      t = cv::threshold(column, dummy, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    }
    cv::threshold(paper.grey, ink, t, 255, p.invert ? cv::THRESH_BINARY : cv::THRESH_BINARY_INV);
  }
  ink.setTo(0, paper.mask == 0);
  return ink;
}

// Bounding box of the drawing: ink components big enough to be strokes, not print or dirt, and
// not thin slivers along the sheet's edge (the table seen past an imperfect paper outline).
cv::Rect drawing_bounds(const cv::Mat& ink) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(ink, labels, stats, centroids, 8, CV_32S);
  const double min_area = 2e-4 * static_cast<double>(ink.total());
  const double sliver_w = 0.03 * ink.cols, sliver_h = 0.03 * ink.rows;
  cv::Rect box;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) < min_area) continue;
    const cv::Rect r(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                     stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    const bool edge_sliver = ((r.y == 0 || r.br().y == ink.rows) && r.height < sliver_h) ||
                             ((r.x == 0 || r.br().x == ink.cols) && r.width < sliver_w);
    if (edge_sliver) continue;
    box = box.area() == 0 ? r : (box | r);
  }
  return box;
}

cv::Size grid_size(const cv::Size& drawing, const DrawingImportParams& p) {
  double f = 0.0;
  if (p.scale) f = *p.scale;
  else f = static_cast<double>(p.cells_across) / std::max(drawing.width, drawing.height);
  const int cols = std::max(1, static_cast<int>(std::lround(drawing.width * f)));
  const int rows = std::max(1, static_cast<int>(std::lround(drawing.height * f)));
  if (cols > CoarseMap::kMaxSideCells || rows > CoarseMap::kMaxSideCells) {
    throw std::invalid_argument("the result would be " + std::to_string(cols) + "x" +
                                std::to_string(rows) + " cells, over " +
                                std::to_string(CoarseMap::kMaxSideCells) + " a side");
  }
  return {cols, rows};
}

// Fraction of ink per cell by area averaging, then the ink-fraction threshold. 255 = occupied.
cv::Mat to_cells(const cv::Mat& ink, const cv::Size& grid, double ink_fraction) {
  cv::Mat ink_f, frac;
  ink.convertTo(ink_f, CV_32F, 1.0 / 255.0);
  cv::resize(ink_f, frac, grid, 0, 0, cv::INTER_AREA);
  cv::Mat occ = frac >= ink_fraction - 1e-6;
  return occ;
}

void remove_specks(cv::Mat& occ, int min_cells) {
  if (min_cells <= 1) return;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(occ, labels, stats, centroids, 8, CV_32S);
  for (int r = 0; r < occ.rows; ++r)
    for (int c = 0; c < occ.cols; ++c) {
      const int l = labels.at<int>(r, c);
      if (l > 0 && l < n && stats.at<int>(l, cv::CC_STAT_AREA) < min_cells) occ.at<std::uint8_t>(r, c) = 0;
    }
}

// Decided on the unmodified map so that closing one gap does not start a cascade.
void close_wall_gaps(cv::Mat& occ) {
  const cv::Mat src = occ.clone();
  const auto o = [&](int r, int c) {
    return r >= 0 && c >= 0 && r < src.rows && c < src.cols && src.at<std::uint8_t>(r, c) != 0;
  };
  for (int r = 0; r < src.rows; ++r)
    for (int c = 0; c < src.cols; ++c)
      if (!o(r, c) && ((o(r, c - 1) && o(r, c + 1)) || (o(r - 1, c) && o(r + 1, c))))
        occ.at<std::uint8_t>(r, c) = 255;
}

void seal_border(cv::Mat& occ) {
  cv::rectangle(occ, cv::Rect(0, 0, occ.cols, occ.rows), 255, 1);
}

struct FreeRegions {
  cv::Mat labels;
  std::vector<int> area;
  std::vector<bool> touches_border;
};

FreeRegions free_regions(const cv::Mat& occ) {
  FreeRegions fr;
  cv::Mat stats, centroids;
  const int n = cv::connectedComponentsWithStats(occ == 0, fr.labels, stats, centroids, 4, CV_32S);
  fr.area.assign(static_cast<std::size_t>(n), 0);
  fr.touches_border.assign(static_cast<std::size_t>(n), false);
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    fr.area[static_cast<std::size_t>(i)] = stats.at<int>(i, cv::CC_STAT_AREA);
    fr.touches_border[static_cast<std::size_t>(i)] =
        x == 0 || y == 0 || x + w == occ.cols || y + h == occ.rows;
  }
  return fr;
}

void fill_regions(cv::Mat& occ, const FreeRegions& fr, const std::vector<bool>& fill) {
  for (int r = 0; r < occ.rows; ++r)
    for (int c = 0; c < occ.cols; ++c) {
      const int l = fr.labels.at<int>(r, c);
      if (l > 0 && fill[static_cast<std::size_t>(l)]) occ.at<std::uint8_t>(r, c) = 255;
    }
}

// Free space reachable from the map's edge lies outside the drawn outline. If nothing is left
// inside (the outline has a gap), the outline is not closed and the step is skipped, with a note.
void fill_outside(cv::Mat& occ, std::vector<std::string>& notes) {
  const FreeRegions fr = free_regions(occ);
  bool any_inside = false;
  for (std::size_t i = 1; i < fr.area.size(); ++i) any_inside |= !fr.touches_border[i];
  if (!any_inside) {
    notes.push_back("the drawn outline is not closed (free space reaches the map's edge "
                    "everywhere): outside not filled");
    return;
  }
  fill_regions(occ, fr, fr.touches_border);
}

void fill_small_regions(cv::Mat& occ, double min_fraction) {
  const FreeRegions fr = free_regions(occ);
  long total = 0;
  for (std::size_t i = 1; i < fr.area.size(); ++i) total += fr.area[i];
  std::vector<bool> fill(fr.area.size(), false);
  for (std::size_t i = 1; i < fr.area.size(); ++i)
    fill[i] = static_cast<double>(fr.area[i]) < min_fraction * static_cast<double>(total);
  fill_regions(occ, fr, fill);
}

CoarseMap to_coarse_map(const cv::Mat& occ) {
  CoarseMap map(occ.rows, occ.cols);
  for (int r = 0; r < occ.rows; ++r)
    for (int c = 0; c < occ.cols; ++c)
      map.set({r, c}, occ.at<std::uint8_t>(r, c) ? Cell::kOccupied : Cell::kFree);
  return map;
}

}  // namespace

std::string DrawingImportParams::describe() const {
  std::ostringstream s;
  s << "threshold=" << (threshold ? std::to_string(*threshold) : std::string("otsu"));
  if (adaptive) s << " adaptive_block_px=" << adaptive_block_px << " adaptive_offset=" << adaptive_offset;
  s << " invert=" << invert << " crop=" << crop;
  if (scale) s << " scale=" << *scale;
  else s << " cells_across=" << cells_across;
  s << " ink_fraction=" << ink_fraction << " min_speck_cells=" << min_speck_cells
    << " close_walls=" << close_walls << " seal_border=" << seal_border
    << " fill_outside=" << fill_outside << " min_region_fraction=" << min_region_fraction;
  return s.str();
}

CoarseMap import_drawing(const cv::Mat& image, const DrawingImportParams& params,
                         DrawingImportStages* stages) {
  validate(params);
  if (image.empty()) throw std::runtime_error("the image is empty");
  if (image.cols > kMaxImageSidePx || image.rows > kMaxImageSidePx) {
    throw std::runtime_error("image is " + std::to_string(image.cols) + "x" +
                             std::to_string(image.rows) + " px, over " +
                             std::to_string(kMaxImageSidePx) + " px a side");
  }
  DrawingImportStages local;
  DrawingImportStages& st = stages ? *stages : local;
  st.grey = to_grey(image);

  Paper paper;
  if (params.crop) {
    paper = rectify_paper(st.grey, &st);
  } else {
    paper.grey = st.grey;
    paper.mask = cv::Mat(st.grey.size(), CV_8U, cv::Scalar(255));
  }
  st.rectified = paper.grey;
  cv::Mat ink = find_ink(paper, params);

  st.drawing_box = cv::Rect(0, 0, ink.cols, ink.rows);
  if (params.crop) {
    const cv::Rect box = drawing_bounds(ink);
    if (box.area() == 0) throw std::runtime_error("nothing is drawn on the paper (no ink found)");
    st.drawing_box = box;
  }
  st.ink = ink(st.drawing_box).clone();

  cv::Mat occ = to_cells(st.ink, grid_size(st.drawing_box.size(), params), params.ink_fraction);
  remove_specks(occ, params.min_speck_cells);
  if (params.close_walls) close_wall_gaps(occ);
  if (params.fill_outside) fill_outside(occ, st.notes);
  if (params.seal_border) seal_border(occ);
  fill_small_regions(occ, params.min_region_fraction);
  if (cv::countNonZero(occ == 0) == 0) {
    throw std::runtime_error("the result has no free cell (try a lower ink fraction, another "
                             "threshold, or --invert)");
  }

  CoarseMap map = to_coarse_map(occ);
  map.metadata().nominal_cell_size_m = params.nominal_cell_size_m;
  map.metadata().processing = params.describe();
  return map;
}

CoarseMap import_drawing_file(const std::filesystem::path& path, const DrawingImportParams& params,
                              DrawingImportStages* stages) {
  return import_drawing_file(path, read_photo(path), params, stages);
}

CoarseMap import_drawing_file(const std::filesystem::path& path, const cv::Mat& image,
                              const DrawingImportParams& params, DrawingImportStages* stages) {
  try {
    CoarseMap map = import_drawing(image, params, stages);
    map.metadata().source = path.filename().string();
    return map;
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    throw MapIoError(path, e.what());
  }
}

}  // namespace cmn
