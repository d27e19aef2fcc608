#include "estimators/scan_occupancy.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

constexpr float kFree = 1.0f;
constexpr float kOccupied = 0.0f;

// Conical sub-rays are spaced at most this far apart (pixels) where they leave the grid: half a
// pixel keeps neighbouring 8-connected Bresenham lines touching everywhere along the wedge.
constexpr double kSubRaySpacingPx = 0.5;
// Guard for scans with a gap or unsorted angles: no beam's cone reaches further than this from
// its own direction on either side.
constexpr double kMaxConeHalfAngleRad = 5.0 * std::numbers::pi / 180.0;

bool is_valid_return(const Scan& scan, float range_m) {
  return std::isfinite(range_m) && range_m > 0.0f && range_m >= scan.range_min_m &&
         range_m <= scan.range_max_m;
}

double wrapped_abs_gap_rad(double a, double b) {
  return std::abs(std::remainder(b - a, 2.0 * std::numbers::pi));
}

// A ray in continuous pixel coordinates (row, col), starting at the hit.
struct PixelRay {
  double row0, col0;  // start, px (the grid's top-left corner is (0, 0))
  double drow, dcol;  // unit direction
};

PixelRay pixel_ray(const LocalOccupancy& grid, double range_m, double angle_rad) {
  const double half = 0.5 * grid.size_px();
  const double range_px = range_m / grid.m_per_px();
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  // x forward -> +col, y left -> -row (LocalOccupancy::pixel_of).
  return {half - range_px * s, half + range_px * c, -s, c};
}

// Distance (px) along the ray from its start to where it leaves the [0, size]^2 box.
double exit_distance_px(const PixelRay& ray, int size_px) {
  const auto axis_exit = [size_px](double p0, double d) {
    if (d > 0.0) return (size_px - p0) / d;
    if (d < 0.0) return -p0 / d;
    return std::numeric_limits<double>::infinity();
  };
  return std::max(0.0, std::min(axis_exit(ray.row0, ray.drow), axis_exit(ray.col0, ray.dcol)));
}

int floor_px(double v) { return static_cast<int>(std::floor(v)); }

void mark(LocalOccupancy& grid, bool col_major, int major, int minor) {
  const int row = col_major ? minor : major, col = col_major ? major : minor;
  if (grid.in_bounds(row, col)) grid.set(row, col, kOccupied);
}

// Marks one 8-connected line from the ray's start, shifted `minor_offset_px` along the minor
// axis, out to the grid edge; pixels outside the grid are skipped (a thick ray's offset lines may
// start outside it). Bresenham's stepping in its error-accumulation form, one pixel per
// major-axis step, but started from the sub-pixel hit rather than from its pixel's corner: two
// rays less than a pixel apart then stay within one pixel of each other everywhere, which is
// what lets conical sub-rays close up without holes.
void mark_line(LocalOccupancy& grid, PixelRay ray, int minor_offset_px) {
  const bool col_major = std::abs(ray.dcol) >= std::abs(ray.drow);
  (col_major ? ray.row0 : ray.col0) += minor_offset_px;
  const double length_px = exit_distance_px(ray, grid.size_px()) + 1.0;
  const double major0 = col_major ? ray.col0 : ray.row0;
  const double minor0 = col_major ? ray.row0 : ray.col0;
  const double d_major = col_major ? ray.dcol : ray.drow;
  const double slope = (col_major ? ray.drow : ray.dcol) / std::abs(d_major);  // |slope| <= 1
  const int dir = d_major > 0.0 ? 1 : -1;
  mark(grid, col_major, floor_px(major0), floor_px(minor0));  // the hit pixel itself
  // Then every major-axis pixel whose centre lies at or beyond the start, sampled at that centre.
  int m = floor_px(major0);
  double centre = m + 0.5;
  if ((centre - major0) * dir < 0.0) {
    m += dir;
    centre += dir;
  }
  double minor = minor0 + slope * std::abs(centre - major0);
  const int m_last = floor_px(major0 + d_major * length_px);
  for (; (m_last - m) * dir >= 0; m += dir, minor += slope) {
    mark(grid, col_major, m, floor_px(minor));
  }
}

// Marks a ray from its start to the grid edge with `half_width_px` extra lines on each side,
// offset along the minor axis so that the lines of a thick ray touch without gaps.
void mark_ray(LocalOccupancy& grid, const PixelRay& ray, int half_width_px) {
  for (int k = -half_width_px; k <= half_width_px; ++k) mark_line(grid, ray, k);
}

// Half the angular gaps from beam i to the previous and next of the first n beams (the first and
// last beam mirror their only neighbour), capped by kMaxConeHalfAngleRad.
void cone_half_angles(const Scan& scan, std::size_t n, std::size_t i, double& below_rad,
                      double& above_rad) {
  const auto gap = [&scan](std::size_t a, std::size_t b) {
    const double g = wrapped_abs_gap_rad(scan.angles_rad[a], scan.angles_rad[b]);
    return std::isfinite(g) ? g : 0.0;  // a NaN neighbour angle gives its side no cone
  };
  const double g_prev = i > 0 ? gap(i - 1, i) : (n > 1 ? gap(i, i + 1) : 0.0);
  const double g_next = i + 1 < n ? gap(i, i + 1) : (n > 1 ? gap(i - 1, i) : 0.0);
  below_rad = std::min(0.5 * g_prev, kMaxConeHalfAngleRad);
  above_rad = std::min(0.5 * g_next, kMaxConeHalfAngleRad);
}

// Fills the wedge of beam i from its hit distance outward with 1-px sub-rays close enough that
// they touch where they leave the grid.
void mark_cone(LocalOccupancy& grid, const Scan& scan, std::size_t n, std::size_t i) {
  double below_rad = 0.0, above_rad = 0.0;
  cone_half_angles(scan, n, i, below_rad, above_rad);
  const double width_rad = below_rad + above_rad;
  const double far_px = 0.5 * std::sqrt(2.0) * grid.size_px();
  const int gaps = static_cast<int>(std::ceil(width_rad * far_px / kSubRaySpacingPx));
  const double range_m = scan.ranges_m[i];
  const double phi = scan.angles_rad[i];
  if (gaps <= 0) {
    mark_ray(grid, pixel_ray(grid, range_m, phi), 0);
    return;
  }
  for (int j = 0; j <= gaps; ++j) {
    const double a = phi - below_rad + width_rad * j / gaps;
    mark_ray(grid, pixel_ray(grid, range_m, a), 0);
  }
}

bool hit_in_grid(const LocalOccupancy& grid, double range_m, double angle_rad) {
  // Beyond half the diagonal nothing is inside; checked first so that a huge range (a driver
  // with range_max = inf) never reaches the float -> int conversion.
  if (range_m > 0.5 * std::sqrt(2.0) * grid.side_m()) return false;
  const PixelRay ray = pixel_ray(grid, range_m, angle_rad);
  return grid.in_bounds(floor_px(ray.row0), floor_px(ray.col0));
}

}  // namespace

int scan_to_local_occupancy(const Scan& scan, const ScanOccupancyParams& params,
                            LocalOccupancy& out) {
  std::fill(out.data().begin(), out.data().end(), kFree);
  const int half_width_px = params.ray_width_px > 1 ? params.ray_width_px / 2 : 0;
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  int used = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float range_m = scan.ranges_m[i];
    const double phi = scan.angles_rad[i];
    if (!is_valid_return(scan, range_m) || !std::isfinite(phi)) continue;
    if (!hit_in_grid(out, range_m, phi)) continue;
    if (params.conical_rays) {
      mark_cone(out, scan, n, i);
    } else {
      mark_ray(out, pixel_ray(out, range_m, phi), half_width_px);
    }
    ++used;
  }
  return used;
}

double front_occupied_fraction(const LocalOccupancy& grid, int cells) {
  if (cells < 3 || cells % 2 == 0) {
    throw std::invalid_argument("front_occupied_fraction: cells must be odd and >= 3, got " + std::to_string(cells));
  }
  const int n = grid.size_px();
  const int t = n / cells, h = cells / 2;
  int occupied = 0, total = 0;
  for (int r = h * t; r < n - h * t; ++r) {
    for (int c = n - h * t; c < n - (h - 1) * t; ++c) {
      occupied += grid.at(r, c) < 0.5f ? 1 : 0;
      ++total;
    }
  }
  return total > 0 ? static_cast<double>(occupied) / total : 0.0;
}

}  // namespace cmn
