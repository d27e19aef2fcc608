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
  if (decimation < 1 || decimation > 8 || width_px / decimation < 1 || height_px / decimation < 1) {
    fail("decimation must be 1..8 and leave a pixel, got " + std::to_string(decimation));
  }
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

DepthIntrinsics SimDepthCamera::out_intrinsics() const { return decimated_intrinsics(params_.intrinsics, params_.decimation); }

bool SimDepthCamera::level() const {
  const auto& r = optical_to_robot_;
  // Horizontal components independent of the optical y, height independent of the optical x.
  return std::abs(r[1]) < 1e-12 && std::abs(r[4]) < 1e-12 && std::abs(r[6]) < 1e-12;
}

// Along the horizontal ray (cx, cy) + s (dx, dy) / |(dx, dy)|, s in metres: where the hidden
// stretches begin and end and where the first wall is, each edge halved down to about a
// millimetre of map as cast() does.
void SimDepthCamera::march_column(double cx, double cy, double dx, double dy) {
  hidden_.clear();
  wall_s_ = std::numeric_limits<double>::infinity();
  const double norm = std::hypot(dx, dy);
  if (norm < 1e-12) return;
  const double ux = dx / norm, uy = dy / norm;
  const double ds = 0.5 * world_.world().meta.resolution_m;
  const double s_max = params_.max_depth_m * norm;  // no pixel of this column reaches further
  const auto at = [&](double s) { return world_.obstacle_at(cx + s * ux, cy + s * uy); };
  const auto edge = [&](double lo, double hi, WorldSim::Obstacle inside_hi) {
    for (int k = 0; k < 6; ++k) {
      const double mid = 0.5 * (lo + hi);
      (at(mid) == inside_hi ? hi : lo) = mid;
    }
    return hi;
  };
  WorldSim::Obstacle prev = WorldSim::Obstacle::kNone;
  for (double s = ds; s < s_max + ds; s += ds) {
    const WorldSim::Obstacle o = at(s);
    if (o == prev) continue;
    if (prev == WorldSim::Obstacle::kHidden) hidden_.back().second = edge(s - ds, s, o);
    if (o == WorldSim::Obstacle::kVisible) {
      wall_s_ = edge(s - ds, s, o);
      return;
    }
    if (o == WorldSim::Obstacle::kHidden) hidden_.emplace_back(edge(s - ds, s, o), std::numeric_limits<double>::infinity());
    prev = o;
  }
}

// The optical depth of a pixel whose ray runs `horizontal` metres across and dz up per metre of
// optical depth from height cz, in the column march_column marched last; inf beyond max_depth_m.
double SimDepthCamera::column_depth(double cz, double horizontal, double dz) const {
  double limit = params_.max_depth_m;
  if (dz < 0.0) limit = std::min(limit, -cz / dz);                           // the floor
  if (dz > 0.0) limit = std::min(limit, (params_.wall_height_m - cz) / dz);  // the ceiling
  double t = horizontal > 1e-12 ? wall_s_ / horizontal : std::numeric_limits<double>::infinity();
  // The optical depths at which the ray is inside the table tops' band.
  double b0 = 0.0, b1 = std::numeric_limits<double>::infinity();
  const double lo = params_.table_bottom_m - cz, hi = params_.table_top_m - cz;
  if (dz > 0.0) b0 = lo / dz, b1 = hi / dz;
  else if (dz < 0.0) b0 = hi / dz, b1 = lo / dz;
  else if (!(lo <= 0.0 && hi >= 0.0)) b1 = -1.0;  // level and outside the band: never inside it
  if (horizontal > 1e-12) {
    for (const auto& [s0, s1] : hidden_) {
      const double enter = std::max(s0 / horizontal, b0), leave = std::min(s1 / horizontal, b1);
      if (enter <= leave) {
        t = std::min(t, enter);
        break;  // the stretches are in order: a later one is met later
      }
    }
  }
  if (t < limit) return t;
  return limit < params_.max_depth_m ? limit : std::numeric_limits<double>::infinity();
}

void SimDepthCamera::scene(const Pose2& robot) {
  const int w = out_width_px(), h = out_height_px();
  const DepthIntrinsics in = out_intrinsics();
  depth_.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0);
  const double c = std::cos(robot.yaw_rad), s = std::sin(robot.yaw_rad);
  const double cx = robot.x() + c * params_.mount.x_m - s * params_.mount.y_m;
  const double cy = robot.y() + s * params_.mount.x_m + c * params_.mount.y_m;
  const double cz = params_.mount.z_m;
  const auto& r = optical_to_robot_;
  const bool by_column = level();
  // The scene first, a column at a time (one march per column when the camera is level)...
  for (int u = 0; u < w; ++u) {
    const double xo = (u - in.ppx_px) / in.fx_px;
    for (int v = 0; v < h; ++v) {
      const double yo = (v - in.ppy_px) / in.fy_px;
      const double rx = r[0] * xo + r[1] * yo + r[2], ry = r[3] * xo + r[4] * yo + r[5], rz = r[6] * xo + r[7] * yo + r[8];
      const double wx = c * rx - s * ry, wy = s * rx + c * ry;
      double& depth = depth_[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u)];
      if (!by_column) {
        depth = cast(cx, cy, cz, wx, wy, rz);
        continue;
      }
      if (v == 0) march_column(cx, cy, wx, wy);
      depth = column_depth(cz, std::hypot(wx, wy), rz);
    }
  }
}

Z16View SimDepthCamera::render(const Pose2& robot, std::vector<std::uint8_t>& z16) {
  const int w = out_width_px(), h = out_height_px();
  z16.assign(2 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  scene(robot);
  // ...then the sensor's artefacts, row by row.
  const double min_z = params_.min_depth_m();
  const double sigma_per_z2 = 0.08 / (params_.intrinsics.fx_px * params_.baseline_m);
  for (std::size_t i = 0; i < depth_.size(); ++i) {
    double depth = depth_[i];
    // Every pixel draws one normal and one uniform, whatever it saw: the stream does not depend
    // on the geometry.
    const double n = normal_(rng_), hole = uniform_(rng_);
    if (!std::isfinite(depth)) continue;
    if (params_.noise) depth += n * sigma_per_z2 * depth * depth;
    if (depth < min_z || depth > params_.max_depth_m || hole < params_.hole_probability) continue;
    const auto mm = static_cast<std::uint16_t>(std::clamp(std::lround(depth * 1000.0), 0L, 65535L));
    z16[2 * i] = static_cast<std::uint8_t>(mm & 0xff);
    z16[2 * i + 1] = static_cast<std::uint8_t>(mm >> 8);
  }
  return {z16.data(), w, h, 2 * static_cast<std::size_t>(w)};
}

void SimDepthCamera::render_rgb(const Pose2& robot, std::vector<std::uint8_t>& rgb) {
  const int w = out_width_px(), h = out_height_px();
  const DepthIntrinsics in = out_intrinsics();
  rgb.assign(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  scene(robot);
  const auto& r = optical_to_robot_;
  const double c = std::cos(robot.yaw_rad), sn = std::sin(robot.yaw_rad);
  const double cx = robot.x() + c * params_.mount.x_m - sn * params_.mount.y_m;
  const double cy = robot.y() + sn * params_.mount.x_m + c * params_.mount.y_m;
  const double cz = params_.mount.z_m;
  const double nudge = 0.5 * world_.world().meta.resolution_m;
  // What a pixel's ray met, told by where it ended: the floor (z 0), the ceiling, else what the
  // map holds just past the end (a wall, or a LiDAR-hidden table top); nothing within range is
  // the far room, dim.
  struct Paint {
    double r, g, b;
  };
  constexpr Paint kFloor{150, 140, 125}, kCeiling{235, 235, 230}, kWall{205, 195, 175}, kTable{140, 90, 50},
      kFar{60, 60, 65};
  for (int v = 0; v < h; ++v) {
    const double yo = (v - in.ppy_px) / in.fy_px;
    for (int u = 0; u < w; ++u) {
      const double xo = (u - in.ppx_px) / in.fx_px;
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      const double t = depth_[i];
      Paint p = kFar;
      double shade = 1.0;
      if (std::isfinite(t)) {
        const double rx = r[0] * xo + r[1] * yo + r[2], ry = r[3] * xo + r[4] * yo + r[5];
        const double z = cz + (r[6] * xo + r[7] * yo + r[8]) * t;
        const double wx = c * rx - sn * ry, wy = sn * rx + c * ry, hz = std::hypot(wx, wy);
        const double past = hz > 1e-12 ? t + nudge / hz : t;
        if (z < 0.01) p = kFloor;
        else if (z > params_.wall_height_m - 0.01) p = kCeiling;
        else p = world_.obstacle_at(cx + wx * past, cy + wy * past) == WorldSim::Obstacle::kHidden ? kTable : kWall;
        shade = 1.0 / (1.0 + 0.15 * t);  // what is further is darker
      }
      rgb[3 * i] = static_cast<std::uint8_t>(std::lround(p.r * shade));
      rgb[3 * i + 1] = static_cast<std::uint8_t>(std::lround(p.g * shade));
      rgb[3 * i + 2] = static_cast<std::uint8_t>(std::lround(p.b * shade));
    }
  }
}

}  // namespace cmn
