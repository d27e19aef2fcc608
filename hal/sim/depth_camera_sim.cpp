#include "hal/sim/depth_camera_sim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

void fail(const std::string& what) { throw std::invalid_argument("sim depth camera: " + what); }

}  // namespace

void SimDepthCameraParams::validate() const {
  if (width_px < 1 || height_px < 1 || width_px > 4096 || height_px > 4096) {
    fail("image size " + std::to_string(width_px) + " x " + std::to_string(height_px) + " is outside 1..4096");
  }
  if (!(intrinsics.fx_px > 0.0) || !(intrinsics.fy_px > 0.0) || !std::isfinite(intrinsics.ppx_px) ||
      !std::isfinite(intrinsics.ppy_px)) {
    fail("intrinsics need fx_px, fy_px > 0 and a finite principal point");
  }
  if (!(baseline_m > 0.0) || !(max_depth_m > min_depth_m()) || !std::isfinite(max_depth_m)) {
    fail("need baseline_m > 0 and max_depth_m above MinZ = fx * baseline / 126 (" + std::to_string(min_depth_m()) + " m)");
  }
  if (!(mount.z_m > 0.0 && mount.z_m < wall_height_m)) fail("mount.z_m must lie between the floor and wall_height_m");
  if (!(table_bottom_m >= 0.0 && table_top_m > table_bottom_m && wall_height_m > table_top_m)) {
    fail("need 0 <= table_bottom_m < table_top_m < wall_height_m");
  }
  if (!(hole_probability >= 0.0 && hole_probability <= 1.0)) fail("hole_probability must be in [0, 1]");
}

SimDepthCamera::SimDepthCamera(const WorldSim& world, const SimDepthCameraParams& params, std::uint64_t seed)
    : world_(world), params_(params), rng_(seed) {
  params_.validate();
  optical_to_robot_ = optical_to_robot_rotation(params_.mount);
}

// Optical depth of the first hit of the ray c + t d (d per metre of optical depth, world frame),
// or infinity beyond max_depth_m.
double SimDepthCamera::cast(double cx, double cy, double cz, double dx, double dy, double dz) const {
  double limit = params_.max_depth_m;
  if (dz < 0.0) limit = std::min(limit, -cz / dz);                                   // the floor
  if (dz > 0.0) limit = std::min(limit, (params_.wall_height_m - cz) / dz);          // the ceiling
  const double horizontal = std::hypot(dx, dy);
  if (horizontal < 1e-9) return limit <= params_.max_depth_m ? limit : std::numeric_limits<double>::infinity();
  const double dt = 0.5 * world_.world().meta.resolution_m / horizontal;
  const auto solid = [&](double t) {
    const WorldSim::Obstacle o = world_.obstacle_at(cx + t * dx, cy + t * dy);
    if (o == WorldSim::Obstacle::kVisible) return true;
    const double z = cz + t * dz;
    return o == WorldSim::Obstacle::kHidden && z >= params_.table_bottom_m && z <= params_.table_top_m;
  };
  for (double t = dt; t < limit; t += dt) {
    if (!solid(t)) continue;
    // The edge lies in (t - dt, t]: halve the bracket down to about a millimetre of map.
    double lo = t - dt, hi = t;
    for (int k = 0; k < 6; ++k) {
      const double mid = 0.5 * (lo + hi);
      (solid(mid) ? hi : lo) = mid;
    }
    return hi;
  }
  return limit < params_.max_depth_m ? limit : std::numeric_limits<double>::infinity();
}

Z16View SimDepthCamera::render(const Pose2& robot, std::vector<std::uint8_t>& z16) {
  const int w = params_.width_px, h = params_.height_px;
  z16.assign(2 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  const double c = std::cos(robot.yaw_rad), s = std::sin(robot.yaw_rad);
  const double cx = robot.x() + c * params_.mount.x_m - s * params_.mount.y_m;
  const double cy = robot.y() + s * params_.mount.x_m + c * params_.mount.y_m;
  const double cz = params_.mount.z_m;
  const auto& r = optical_to_robot_;
  const double min_z = params_.min_depth_m();
  const double sigma_per_z2 = 0.08 / (params_.intrinsics.fx_px * params_.baseline_m);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const double xo = (u - params_.intrinsics.ppx_px) / params_.intrinsics.fx_px;
      const double yo = (v - params_.intrinsics.ppy_px) / params_.intrinsics.fy_px;
      const double rx = r[0] * xo + r[1] * yo + r[2], ry = r[3] * xo + r[4] * yo + r[5], rz = r[6] * xo + r[7] * yo + r[8];
      double depth = cast(cx, cy, cz, c * rx - s * ry, s * rx + c * ry, rz);
      // Every pixel draws one normal and one uniform, whatever it saw: the stream does not
      // depend on the geometry.
      const double n = normal_(rng_), hole = uniform_(rng_);
      if (!std::isfinite(depth)) continue;
      if (params_.noise) depth += n * sigma_per_z2 * depth * depth;
      if (depth < min_z || depth > params_.max_depth_m || hole < params_.hole_probability) continue;
      const auto mm = static_cast<std::uint16_t>(std::clamp(std::lround(depth * 1000.0), 0L, 65535L));
      const std::size_t i = 2 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u));
      z16[i] = static_cast<std::uint8_t>(mm & 0xff);
      z16[i + 1] = static_cast<std::uint8_t>(mm >> 8);
    }
  }
  return {z16.data(), w, h, 2 * static_cast<std::size_t>(w)};
}

}  // namespace cmn
