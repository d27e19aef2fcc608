#include "estimators/depth_occupancy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kFree = 1.0f;
constexpr float kOccupied = 0.0f;
// Rays are sampled every half pixel: 8-connected lines at that step leave no gap.
constexpr double kStepPx = 0.5;

void fail(const std::string& what) { throw std::invalid_argument("depth occupancy: " + what); }

bool finite_all(std::initializer_list<double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// Distance (px) from (row, col) along the unit direction (drow, dcol) to the edge of [0, size]^2;
// 0 when the start is outside.
double exit_px(double row, double col, double drow, double dcol, int size) {
  if (row < 0.0 || col < 0.0 || row > size || col > size) return 0.0;
  const auto axis = [size](double p, double d) {
    if (d > 0.0) return (size - p) / d;
    if (d < 0.0) return -p / d;
    return std::numeric_limits<double>::infinity();
  };
  return std::min(axis(row, drow), axis(col, dcol));
}

// Sets the grid's pixels along the ray from (row, col) between from_px and to_px (clamped to the
// grid) to `value`; occupied overwrites anything, free only what is unknown.
void paint(LocalOccupancy& out, double row, double col, double drow, double dcol, double from_px, double to_px,
           float value) {
  const int size = out.size_px();
  to_px = std::min(to_px, exit_px(row, col, drow, dcol, size));
  for (double t = std::max(0.0, from_px); t <= to_px; t += kStepPx) {
    const int r = static_cast<int>(std::floor(row + t * drow));
    const int c = static_cast<int>(std::floor(col + t * dcol));
    if (!out.in_bounds(r, c)) continue;
    if (value == kOccupied || out.at(r, c) == kOccupancyUnknown) out.set(r, c, value);
  }
}

}  // namespace

void DepthOccupancyParams::validate() const {
  const auto& in = intrinsics;
  if (!finite_all({in.fx_px, in.fy_px, in.ppx_px, in.ppy_px})) fail("intrinsics must be finite");
  if (!(in.fx_px > 0.0) || !(in.fy_px > 0.0)) {
    fail("intrinsics fx_px and fy_px must be > 0, got " + std::to_string(in.fx_px) + " and " + std::to_string(in.fy_px));
  }
  if (!finite_all({mount.x_m, mount.y_m, mount.z_m, mount.roll_rad, mount.pitch_rad, mount.yaw_rad})) {
    fail("mount pose must be finite");
  }
  if (!(depth_units_m > 0.0) || !std::isfinite(depth_units_m)) fail("depth_units_m must be > 0");
  if (decimation < 1 || decimation > 16) fail("decimation must be 1..16, got " + std::to_string(decimation));
  if (!(min_depth_m >= 0.0) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    fail("need 0 <= min_depth_m < max_depth_m, got " + std::to_string(min_depth_m) + " and " + std::to_string(max_depth_m));
  }
  if (!(min_height_m >= 0.0) || !(max_height_m > min_height_m) || !std::isfinite(max_height_m)) {
    fail("need 0 <= min_height_m < max_height_m, got " + std::to_string(min_height_m) + " and " +
         std::to_string(max_height_m));
  }
  if (!(mount.z_m >= min_height_m && mount.z_m <= max_height_m)) {
    fail("the camera's height mount.z_m " + std::to_string(mount.z_m) + " m must lie in the obstacle band [" +
         std::to_string(min_height_m) + ", " + std::to_string(max_height_m) + "] m");
  }
  if (!(bin_rad >= 1e-4 && bin_rad <= 0.1)) fail("bin_rad must be in [0.0001, 0.1], got " + std::to_string(bin_rad));
}

DepthOccupancy::DepthOccupancy(const DepthOccupancyParams& params, int width_px, int height_px)
    : params_(params), width_(width_px), height_(height_px) {
  params_.validate();
  if (width_px <= 0 || height_px <= 0 || width_px > 8192 || height_px > 8192) {
    fail("image size " + std::to_string(width_px) + " x " + std::to_string(height_px) + " is outside 1..8192");
  }
  const auto rot = optical_to_robot_rotation(params_.mount);
  cam_x_m_ = params_.mount.x_m;
  cam_y_m_ = params_.mount.y_m;
  bins_ = static_cast<int>(std::ceil(2.0 * kPi / params_.bin_rad));
  const int step = params_.decimation;
  for (int v = 0; v < height_px; v += step) {
    for (int u = 0; u < width_px; u += step) {
      // The ray of one metre of optical depth, in the robot frame.
      const double xo = (u - params_.intrinsics.ppx_px) / params_.intrinsics.fx_px;
      const double yo = (v - params_.intrinsics.ppy_px) / params_.intrinsics.fy_px;
      const double rx = rot[0] * xo + rot[1] * yo + rot[2];
      const double ry = rot[3] * xo + rot[4] * yo + rot[5];
      const double rz = rot[6] * xo + rot[7] * yo + rot[8];
      const double horizontal = std::hypot(rx, ry);
      int bin = -1;
      if (horizontal > 1e-6) {
        bin = static_cast<int>(std::floor((std::atan2(ry, rx) + kPi) / params_.bin_rad));
        bin = std::clamp(bin, 0, bins_ - 1);
      }
      bin_.push_back(bin);
      k_range_.push_back(static_cast<float>(horizontal));
      k_height_.push_back(static_cast<float>(rz));
    }
  }
  nearest_m_.resize(static_cast<std::size_t>(bins_));
  free_m_.resize(static_cast<std::size_t>(bins_));
  rays_.bin.reserve(static_cast<std::size_t>(bins_));
  rays_.free_m.reserve(static_cast<std::size_t>(bins_));
  rays_.obstacle_m.reserve(static_cast<std::size_t>(bins_));
}

DepthOccupancyStats DepthOccupancy::extract(const Z16View& image, DepthRays& out) {
  if (image.width_px != width_ || image.height_px != height_) {
    fail("the image is " + std::to_string(image.width_px) + " x " + std::to_string(image.height_px) +
         ", expected " + std::to_string(width_) + " x " + std::to_string(height_));
  }
  if (image.data == nullptr || image.stride_bytes < 2 * static_cast<std::size_t>(width_)) {
    fail("the image's stride " + std::to_string(image.stride_bytes) + " is short of " + std::to_string(2 * width_) +
         " bytes (or it has no data)");
  }
  DepthOccupancyStats stats;
  std::fill(nearest_m_.begin(), nearest_m_.end(), std::numeric_limits<float>::infinity());
  std::fill(free_m_.begin(), free_m_.end(), 0.0f);
  const auto units = static_cast<float>(params_.depth_units_m);
  const auto min_d = static_cast<float>(params_.min_depth_m), max_d = static_cast<float>(params_.max_depth_m);
  const auto cam_z = static_cast<float>(params_.mount.z_m);
  const auto lo = static_cast<float>(params_.min_height_m), hi = static_cast<float>(params_.max_height_m);
  const int step = params_.decimation;
  std::size_t i = 0;
  for (int v = 0; v < height_; v += step) {
    for (int u = 0; u < width_; u += step, ++i) {
      const float depth = static_cast<float>(image.at(u, v)) * units;
      if (!(depth >= min_d && depth <= max_d)) continue;  // 0 is no data: unknown, not free
      ++stats.valid_pixels;
      const std::int32_t b = bin_[i];
      if (b < 0) continue;
      const float range = depth * k_range_[i];
      const float dz = depth * k_height_[i];
      const float height = cam_z + dz;
      const auto bi = static_cast<std::size_t>(b);
      if (height < lo) {
        ++stats.floor_pixels;
        free_m_[bi] = std::max(free_m_[bi], range);
      } else if (height > hi) {
        ++stats.above_pixels;
        free_m_[bi] = std::max(free_m_[bi], range * (hi - cam_z) / dz);  // where it left the band
      } else {
        ++stats.obstacle_pixels;
        free_m_[bi] = std::max(free_m_[bi], range);
        nearest_m_[bi] = std::min(nearest_m_[bi], range);
      }
    }
  }
  out.origin_x_m = cam_x_m_;
  out.origin_y_m = cam_y_m_;
  out.bin_rad = params_.bin_rad;
  out.bin.clear();
  out.free_m.clear();
  out.obstacle_m.clear();
  for (int b = 0; b < bins_; ++b) {
    const auto bi = static_cast<std::size_t>(b);
    // A ray is free only up to its azimuth's nearest obstacle.
    const float free_to = std::min(free_m_[bi], nearest_m_[bi]);
    if (!(free_to > 0.0f) && !std::isfinite(nearest_m_[bi])) continue;
    out.bin.push_back(b);
    out.free_m.push_back(free_to);
    out.obstacle_m.push_back(nearest_m_[bi]);
  }
  stats.rays = static_cast<int>(out.bin.size());
  return stats;
}

DepthOccupancyStats DepthOccupancy::build(const Z16View& image, LocalOccupancy& out) {
  const DepthOccupancyStats stats = extract(image, rays_);
  const PlacedDepthView view{&rays_, 0.0};
  draw_depth_views({&view, 1}, 1.0, true, out);
  return stats;
}

int append_depth_obstacles(const PlacedDepthView& view, Scan& scan) {
  if (view.rays == nullptr) fail("the view has no rays");
  const DepthRays& rays = *view.rays;
  const double c = std::cos(view.yaw_rad), s = std::sin(view.yaw_rad);
  int added = 0;
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  scan.angles_rad.resize(n);
  scan.ranges_m.resize(n);
  for (std::size_t i = 0; i < rays.bin.size(); ++i) {
    if (!std::isfinite(rays.obstacle_m[i])) continue;
    const double a = -kPi + (rays.bin[i] + 0.5) * rays.bin_rad;
    const double vx = rays.origin_x_m + rays.obstacle_m[i] * std::cos(a);
    const double vy = rays.origin_y_m + rays.obstacle_m[i] * std::sin(a);
    const double x = c * vx - s * vy, y = s * vx + c * vy;
    const auto range = static_cast<float>(std::hypot(x, y));
    if (!(range > 0.0f)) continue;
    scan.angles_rad.push_back(static_cast<float>(std::atan2(y, x)));
    scan.ranges_m.push_back(range);
    scan.range_min_m = std::min(scan.range_min_m, range);
    scan.range_max_m = std::max(scan.range_max_m, range);
    ++added;
  }
  return added;
}

void draw_depth_views(std::span<const PlacedDepthView> views, double stretch, bool clear, LocalOccupancy& out) {
  if (!(stretch > 0.0) || !std::isfinite(stretch)) fail("the stretch must be > 0, got " + std::to_string(stretch));
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (views[k].rays == nullptr) fail("view " + std::to_string(k) + " has no rays");
    if (!std::isfinite(views[k].yaw_rad)) fail("the yaw of view " + std::to_string(k) + " is not finite");
  }
  if (clear) std::fill(out.data().begin(), out.data().end(), kOccupancyUnknown);
  const double half = 0.5 * out.size_px(), px = out.m_per_px();
  // Free first, then occupied over it, across every view.
  for (const float value : {kFree, kOccupied}) {
    for (const PlacedDepthView& v : views) {
      const DepthRays& rays = *v.rays;
      const double c = std::cos(v.yaw_rad), s = std::sin(v.yaw_rad);
      // The camera turned with the robot about its centre; then the side axis stretched.
      const double ox = c * rays.origin_x_m - s * rays.origin_y_m;
      const double oy = (s * rays.origin_x_m + c * rays.origin_y_m) * stretch;
      const double row = half - oy / px, col = half + ox / px;
      for (std::size_t i = 0; i < rays.bin.size(); ++i) {
        const double from_m = value == kFree ? 0.0 : rays.obstacle_m[i];
        const double to_m = value == kFree ? rays.free_m[i] : std::numeric_limits<double>::infinity();
        if (value == kFree ? !(to_m > 0.0) : !std::isfinite(from_m)) continue;
        const double a = -kPi + (rays.bin[i] + 0.5) * rays.bin_rad + v.yaw_rad;
        const double dx = std::cos(a), dy = std::sin(a) * stretch;
        const double length = std::hypot(dx, dy);  // metres drawn per metre of the ray
        paint(out, row, col, -dy / length, dx / length, from_m * length / px, to_m * length / px, value);
      }
    }
  }
}

void thesis_cloud_to_local_occupancy(std::span<const std::array<float, 3>> optical_points, LocalOccupancy& out) {
  std::fill(out.data().begin(), out.data().end(), kFree);
  const double res = out.m_per_px();
  const double half_m = 0.5 * out.side_m();
  const double centre = 0.5 * out.size_px();
  const double d_max_px = std::sqrt(2.0) * centre;
  for (const auto& p : optical_points) {
    const double x = p[0], z = p[2];
    if (!(z >= 0.01) || !(z <= half_m) || !(std::abs(x) <= half_m)) continue;
    const double dr = x / res, dc = z / res;
    const double phi = std::atan2(dr, dc);
    // From the hit out to the max-range cell along the ray (seed: r_max = r_c + d_max sin phi ...).
    const double hit_px = std::hypot(dr, dc);
    const double drow = std::sin(phi), dcol = std::cos(phi);
    for (double t = hit_px; t <= d_max_px; t += kStepPx) {
      const int r = static_cast<int>(std::floor(centre + t * drow));
      const int c = static_cast<int>(std::floor(centre + t * dcol));
      if (out.in_bounds(r, c)) out.set(r, c, kOccupied);
    }
  }
}

}  // namespace cmn
