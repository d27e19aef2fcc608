#include "estimators/wall_direction.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace cmn {
namespace {

constexpr double kQuarterTurnRad = 0.5 * std::numbers::pi;

struct Point {
  double x, y;
};

// One return's local wall: direction (radians, any branch) and the weight it votes with.
struct LocalLine {
  double direction_rad = 0.0;
  double weight = 0.0;
};

std::vector<Point> valid_points(const Scan& scan) {
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  std::vector<Point> pts;
  pts.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float r = scan.ranges_m[i];
    const double a = scan.angles_rad[i];
    if (!std::isfinite(r) || !(r > 0.0f) || r < scan.range_min_m || r > scan.range_max_m ||
        !std::isfinite(a)) {
      continue;
    }
    pts.push_back({r * std::cos(a), r * std::sin(a)});
  }
  return pts;
}

double distance_m(const Point& a, const Point& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// The run of consecutive points around i that stay within `radius` of it: [first, last].
void window_around(const std::vector<Point>& pts, std::size_t i, double radius, std::size_t& first,
                   std::size_t& last) {
  first = i;
  while (first > 0 && distance_m(pts[first - 1], pts[i]) <= radius) --first;
  last = i;
  while (last + 1 < pts.size() && distance_m(pts[last + 1], pts[i]) <= radius) ++last;
}

// Principal-axis fit of pts[first..last]; weight = wall length the point stands for x linearity
// (1 - minor / major eigenvalue: 1 on a straight wall, 0 for an isotropic blob).
LocalLine fit_local_line(const std::vector<Point>& pts, std::size_t i, std::size_t first,
                         std::size_t last, double radius) {
  const double count = static_cast<double>(last - first + 1);
  double mx = 0.0, my = 0.0;
  for (std::size_t j = first; j <= last; ++j) {
    mx += pts[j].x;
    my += pts[j].y;
  }
  mx /= count;
  my /= count;
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (std::size_t j = first; j <= last; ++j) {
    const double dx = pts[j].x - mx, dy = pts[j].y - my;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
  }
  const double mean = 0.5 * (sxx + syy);
  const double spread = std::hypot(0.5 * (sxx - syy), sxy);
  const double major = mean + spread, minor = mean - spread;
  if (!(major > 0.0)) return {};
  // Half the gap to each neighbour, a gap wider than the window (a depth jump) counting nothing.
  const auto half_gap = [&](std::size_t a, std::size_t b) {
    const double d = distance_m(pts[a], pts[b]);
    return d <= radius ? 0.5 * d : 0.0;
  };
  const double length_m = (i > 0 ? half_gap(i - 1, i) : 0.0) +
                          (i + 1 < pts.size() ? half_gap(i, i + 1) : 0.0);
  return {0.5 * std::atan2(2.0 * sxy, sxx - syy), length_m * (1.0 - minor / major)};
}

std::vector<LocalLine> local_lines(const std::vector<Point>& pts, const WallDirectionParams& p) {
  std::vector<LocalLine> lines;
  lines.reserve(pts.size());
  const auto min_points = static_cast<std::size_t>(std::max(3, p.min_window_points));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::size_t first = 0, last = 0;
    window_around(pts, i, p.window_radius_m, first, last);
    if (last - first + 1 < min_points) continue;
    const LocalLine l = fit_local_line(pts, i, first, last, p.window_radius_m);
    if (l.weight > 0.0) lines.push_back(l);
  }
  return lines;
}

// Weighted mean of the directions folded modulo 90 degrees (angles x4 on the unit circle).
struct FoldedMean {
  double direction_rad = 0.0;
  double concentration = 0.0;
  double weight = 0.0;
};

FoldedMean folded_mean(const std::vector<LocalLine>& lines) {
  double c = 0.0, s = 0.0, w = 0.0;
  for (const LocalLine& l : lines) {
    c += l.weight * std::cos(4.0 * l.direction_rad);
    s += l.weight * std::sin(4.0 * l.direction_rad);
    w += l.weight;
  }
  if (!(w > 0.0)) return {};
  return {0.25 * std::atan2(s, c), std::hypot(c, s) / w, w};
}

// Offset of a direction from a reference, folded into [-pi/4, pi/4].
double folded_offset_rad(double direction_rad, double reference_rad) {
  return std::remainder(direction_rad - reference_rad, kQuarterTurnRad);
}

// Second pass: the weighted mean offset of the directions near the first estimate.
double refine(const std::vector<LocalLine>& lines, double coarse_rad, double half_width_rad) {
  double sum = 0.0, w = 0.0;
  for (const LocalLine& l : lines) {
    const double d = folded_offset_rad(l.direction_rad, coarse_rad);
    if (std::abs(d) > half_width_rad) continue;
    sum += l.weight * d;
    w += l.weight;
  }
  return w > 0.0 ? coarse_rad + sum / w : coarse_rad;
}

// Into [-pi/4, pi/4).
double to_result_range(double a) {
  double r = std::remainder(a, kQuarterTurnRad);
  if (r >= 0.25 * std::numbers::pi) r -= kQuarterTurnRad;
  return r;
}

}  // namespace

std::optional<double> dominant_wall_direction_rad(const Scan& scan,
                                                  const WallDirectionParams& params) {
  const std::vector<LocalLine> lines = local_lines(valid_points(scan), params);
  const FoldedMean coarse = folded_mean(lines);
  if (coarse.weight < params.min_support_m || !(coarse.weight > 0.0) ||
      coarse.concentration < params.min_concentration) {
    return std::nullopt;
  }
  return to_result_range(refine(lines, coarse.direction_rad, params.inlier_half_width_rad));
}

}  // namespace cmn
