#include "daemon/runtime/depth_views.hpp"

#include <algorithm>
#include <chrono>

namespace cmn::daemon {
namespace {

DepthOccupancyParams with_geometry(DepthOccupancyParams p, const hal::DepthGeometry& g) {
  p.intrinsics = g.intrinsics;
  p.mount = g.mount;
  p.depth_units_m = g.depth_units_m;
  p.bin_rad = depth_bin_rad(g, p.decimation);
  return p;
}

}  // namespace

double depth_bin_rad(const hal::DepthGeometry& geometry, int decimation) {
  if (!(geometry.intrinsics.fx_px > 0.0)) return DepthOccupancyParams{}.bin_rad;  // validate() names it
  return 0.8 * std::max(decimation, 1) / geometry.intrinsics.fx_px;
}

DepthViews::DepthViews(const hal::DepthGeometry& geometry, DepthOccupancyParams band)
    : geometry_(geometry), occupancy_(with_geometry(band, geometry), geometry.width_px, geometry.height_px) {}

std::string DepthViews::take(hal::DepthCamera& camera, hal::TimeNs after_ns, double yaw_rad,
                             const std::function<bool()>& keep_waiting) {
  process();
  if (count_ >= static_cast<int>(views_.size())) return "four views taken already";
  while (!(camera.latest_depth(frame_) && frame_.stamp_ns > after_ns)) {
    if (!keep_waiting()) return "no frame since the robot came to rest";
  }
  if (frame_.width_px != geometry_.width_px || frame_.height_px != geometry_.height_px) {
    return "a " + std::to_string(frame_.width_px) + " x " + std::to_string(frame_.height_px) + " frame, " +
           std::to_string(geometry_.width_px) + " x " + std::to_string(geometry_.height_px) + " expected";
  }
  if (frame_.stride_bytes < 2 * static_cast<std::size_t>(frame_.width_px) ||
      frame_.z16.size() < frame_.stride_bytes * static_cast<std::size_t>(frame_.height_px)) {
    return "a frame shorter than its size says";
  }
  kept_ = true;
  kept_yaw_rad_ = yaw_rad;
  return {};
}

void DepthViews::process() {
  if (!kept_) return;
  const auto t0 = std::chrono::steady_clock::now();
  const auto i = static_cast<std::size_t>(count_);
  occupancy_.extract(frame_.view(), rays_[i]);
  views_[i] = {&rays_[i], kept_yaw_rad_};
  ++count_;
  kept_ = false;
  processing_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace cmn::daemon
