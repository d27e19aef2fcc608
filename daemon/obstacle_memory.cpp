#include "daemon/obstacle_memory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cmn {

void ObstacleMemoryParams::validate() const {
  const auto bad = [](const std::string& what) { throw std::invalid_argument("obstacle memory: " + what); };
  if (!(memory_s >= 0.0 && memory_s <= 600.0)) bad("memory_s must be in [0, 600] s");
  if (!(radius_m > 0.0 && std::isfinite(radius_m))) bad("radius_m must be a positive number of metres");
  if (!(cell_m > 0.0 && std::isfinite(cell_m))) bad("cell_m must be a positive number of metres");
  if (!(keep_near_m >= 0.0 && keep_near_m <= radius_m)) bad("keep_near_m must be in [0, radius_m]");
  if (capacity == 0) bad("capacity must be at least 1");
}

ObstacleMemory::ObstacleMemory(const ObstacleMemoryParams& params) : params_(params) { params_.validate(); }

namespace {

std::uint64_t cell_key(double x_m, double y_m, double cell_m) {
  const auto ix = static_cast<std::int64_t>(std::floor(x_m / cell_m));
  const auto iy = static_cast<std::int64_t>(std::floor(y_m / cell_m));
  return (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffULL);
}

}  // namespace

void ObstacleMemory::add(const Scan& returns, const rt::PlanarPose& at, double now_s) {
  if (params_.memory_s <= 0.0) return;
  const double c = std::cos(at.yaw_rad), s = std::sin(at.yaw_rad);
  const std::size_t n = std::min(returns.angles_rad.size(), returns.ranges_m.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double r = returns.ranges_m[i], a = returns.angles_rad[i];
    if (!std::isfinite(r) || !(r > 0.0) || !std::isfinite(a)) continue;
    const double fx = r * std::cos(a), fy = r * std::sin(a);
    const RememberedObstacle p{at.x_m + c * fx - s * fy, at.y_m + s * fx + c * fy, now_s};
    cells_[cell_key(p.x_m, p.y_m, params_.cell_m)] = p;
  }
  rebuild();
}

void ObstacleMemory::forget(const rt::PlanarPose& robot, double now_s) {
  const double r2 = params_.radius_m * params_.radius_m, near2 = params_.keep_near_m * params_.keep_near_m;
  std::erase_if(cells_, [&](const auto& kv) {
    const RememberedObstacle& p = kv.second;
    const double dx = p.x_m - robot.x_m, dy = p.y_m - robot.y_m, d2 = dx * dx + dy * dy;
    const bool aged = !(now_s - p.seen_s <= params_.memory_s);
    return d2 > r2 || (aged && d2 > near2);
  });
  rebuild();
}

void ObstacleMemory::rebuild() {
  points_.clear();
  points_.reserve(cells_.size());
  for (const auto& kv : cells_) points_.push_back(kv.second);
  std::sort(points_.begin(), points_.end(), [](const RememberedObstacle& a, const RememberedObstacle& b) {
    if (a.seen_s != b.seen_s) return a.seen_s > b.seen_s;
    if (a.x_m != b.x_m) return a.x_m < b.x_m;
    return a.y_m < b.y_m;
  });
  if (points_.size() > params_.capacity) {
    for (std::size_t i = params_.capacity; i < points_.size(); ++i)
      cells_.erase(cell_key(points_[i].x_m, points_[i].y_m, params_.cell_m));
    points_.resize(params_.capacity);
  }
}

}  // namespace cmn
