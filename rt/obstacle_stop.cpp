#include "rt/obstacle_stop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cmn::rt {
namespace {

[[noreturn]] void throw_bad_param(const char* field, double value, const char* reason) {
  throw std::invalid_argument(std::string("obstacle stop params: ") + field + " = " +
                              std::to_string(value) + ": " + reason);
}

int floor_px(double v) { return static_cast<int>(std::floor(v)); }

// The same validity test as estimators/scan_occupancy.cpp (float comparisons included).
bool is_valid_return(const hal::ScanSample& scan, float range_m) {
  return std::isfinite(range_m) && range_m > 0.0f && range_m >= scan.range_min_m &&
         range_m <= scan.range_max_m;
}

PixelBox front_region(const ObstacleStopParams& p) {
  // estimators/scan_occupancy.hpp front_occupied_fraction(): t = size / cells, h = cells / 2.
  const int n = p.grid.size_px, t = n / p.cells, h = p.cells / 2;
  return {h * t, n - h * t, n - h * t, n - (h - 1) * t};
}

}  // namespace

void ObstacleStopParams::validate() const {
  if (grid.size_px < 8 || grid.size_px > 4096) {
    throw_bad_param("grid.size_px", grid.size_px, "must be in 8..4096");
  }
  if (!std::isfinite(grid.m_per_px) || !(grid.m_per_px > 0.0)) {
    throw_bad_param("grid.m_per_px", grid.m_per_px, "must be finite and > 0");
  }
  if (cells < 3 || cells % 2 == 0 || cells > grid.size_px) {
    throw_bad_param("cells", cells, "must be odd, >= 3 and <= grid.size_px");
  }
  if (ray_width_px < 1) throw_bad_param("ray_width_px", ray_width_px, "must be >= 1");
  if (!(occupied_fraction > 0.0 && occupied_fraction < 1.0)) {
    throw_bad_param("occupied_fraction", occupied_fraction, "must be in (0, 1)");
  }
  if (!std::isfinite(max_scan_age_s) || !(max_scan_age_s > 0.0)) {
    throw_bad_param("max_scan_age_s", max_scan_age_s, "must be finite and > 0");
  }
}

// A ray in continuous pixel coordinates (row, col) from the hit outward, unit direction.
struct ObstacleStop::PixelRay {
  double row0, col0;
  double drow, dcol;
};

ObstacleStop::ObstacleStop(const ObstacleStopParams& params) : params_(params) {
  params_.validate();
  region_ = front_region(params_);
  marked_.assign(static_cast<std::size_t>(region_.rows()) * static_cast<std::size_t>(region_.cols()),
                 0);
}

ObstacleCheck ObstacleStop::rt_check(hal::TimeNs now_ns, const hal::ScanSample* scan) {
  if (scan == nullptr || scan->stamp_ns == 0) return {ForwardVerdict::kNoScan, 0.0};
  const double age_s = static_cast<double>(now_ns - scan->stamp_ns) * 1e-9;
  if (!(std::abs(age_s) <= params_.max_scan_age_s)) return {ForwardVerdict::kScanStale, 0.0};
  const double fraction = rt_front_occupied_fraction(*scan);
  const bool blocked = fraction > params_.occupied_fraction;
  return {blocked ? ForwardVerdict::kObstacle : ForwardVerdict::kClear, fraction};
}

double ObstacleStop::rt_front_occupied_fraction(const hal::ScanSample& scan) {
  std::fill(marked_.begin(), marked_.end(), std::uint8_t{0});
  marked_count_ = 0;
  const int n = params_.grid.size_px;
  const double m_per_px = params_.grid.m_per_px;
  const double half = 0.5 * n;
  const double reach_m = 0.5 * std::sqrt(2.0) * (n * m_per_px);
  const std::uint32_t beams = std::min<std::uint32_t>(scan.beams, hal::kMaxScanBeams);
  for (std::uint32_t i = 0; i < beams; ++i) {
    const float range_m = scan.ranges_m[i];
    const double phi = scan.angles_rad[i];
    if (!is_valid_return(scan, range_m) || !std::isfinite(phi)) continue;
    if (range_m > reach_m) continue;  // as hit_in_grid: no hit beyond half the diagonal
    const double range_px = range_m / m_per_px;
    const double c = std::cos(phi), s = std::sin(phi);
    const PixelRay ray{half - range_px * s, half + range_px * c, -s, c};
    if (floor_px(ray.row0) < 0 || floor_px(ray.col0) < 0 || floor_px(ray.row0) >= n ||
        floor_px(ray.col0) >= n) {
      continue;  // the hit lies outside the grid: the grid draws nothing for it
    }
    if (reaches_region(ray)) rt_mark_ray(ray);
  }
  const int total = region_.rows() * region_.cols();
  return total > 0 ? static_cast<double>(marked_count_) / total : 0.0;
}

// Whether the ray's line, from its hit to the grid edge, passes within the Bresenham rounding and
// the ray's half width of the region (slab test on the region grown by that slack). A cheap
// cull: a ray that passes it is still stepped exactly.
bool ObstacleStop::reaches_region(const PixelRay& ray) const {
  const double slack = params_.ray_width_px / 2 + 1.5;
  double t_lo = 0.0, t_hi = std::numeric_limits<double>::infinity();
  const auto slab = [&](double p0, double d, double lo, double hi) {
    if (d == 0.0) return p0 >= lo && p0 <= hi;
    double a = (lo - p0) / d, b = (hi - p0) / d;
    if (a > b) std::swap(a, b);
    t_lo = std::max(t_lo, a);
    t_hi = std::min(t_hi, b);
    return t_lo <= t_hi;
  };
  return slab(ray.row0, ray.drow, region_.row_begin - slack, region_.row_end + slack) &&
         slab(ray.col0, ray.dcol, region_.col_begin - slack, region_.col_end + slack);
}

void ObstacleStop::rt_mark_ray(const PixelRay& ray) {
  const int half_width_px = params_.ray_width_px > 1 ? params_.ray_width_px / 2 : 0;
  for (int k = -half_width_px; k <= half_width_px; ++k) rt_mark_line(ray, k);
}

void ObstacleStop::rt_mark(bool col_major, int major, int minor) {
  const int row = col_major ? minor : major, col = col_major ? major : minor;
  if (row < region_.row_begin || row >= region_.row_end || col < region_.col_begin ||
      col >= region_.col_end) {
    return;
  }
  const auto index = static_cast<std::size_t>(row - region_.row_begin) *
                         static_cast<std::size_t>(region_.cols()) +
                     static_cast<std::size_t>(col - region_.col_begin);
  if (marked_[index] == 0) {
    marked_[index] = 1;
    ++marked_count_;
  }
}

// Step for step estimators/scan_occupancy.cpp mark_line() (same arithmetic, so the same pixels),
// except that it stops once past the region along the major axis.
void ObstacleStop::rt_mark_line(PixelRay ray, int minor_offset_px) {
  const int n = params_.grid.size_px;
  const bool col_major = std::abs(ray.dcol) >= std::abs(ray.drow);
  (col_major ? ray.row0 : ray.col0) += minor_offset_px;
  const auto axis_exit = [n](double p0, double d) {
    if (d > 0.0) return (n - p0) / d;
    if (d < 0.0) return -p0 / d;
    return std::numeric_limits<double>::infinity();
  };
  const double exit_px =
      std::max(0.0, std::min(axis_exit(ray.row0, ray.drow), axis_exit(ray.col0, ray.dcol)));
  const double length_px = exit_px + 1.0;
  const double major0 = col_major ? ray.col0 : ray.row0;
  const double minor0 = col_major ? ray.row0 : ray.col0;
  const double d_major = col_major ? ray.dcol : ray.drow;
  const double slope = (col_major ? ray.drow : ray.dcol) / std::abs(d_major);
  const int dir = d_major > 0.0 ? 1 : -1;
  rt_mark(col_major, floor_px(major0), floor_px(minor0));
  int m = floor_px(major0);
  double centre = m + 0.5;
  if ((centre - major0) * dir < 0.0) {
    m += dir;
    centre += dir;
  }
  double minor = minor0 + slope * std::abs(centre - major0);
  // Past this major index the line has left the region for good.
  const int major_begin = col_major ? region_.col_begin : region_.row_begin;
  const int major_end = col_major ? region_.col_end : region_.row_end;
  const int m_beyond = dir > 0 ? major_end : major_begin - 1;
  const int m_last = floor_px(major0 + d_major * length_px);
  for (; (m_last - m) * dir >= 0 && (m_beyond - m) * dir > 0; m += dir, minor += slope) {
    rt_mark(col_major, m, floor_px(minor));
  }
}

}  // namespace cmn::rt
