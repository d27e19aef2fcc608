#include "hal/sim/world_sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/distance_transform.hpp"

namespace cmn {
namespace {

constexpr double kMaxStepM = 0.01;          // forward() collision checks at least every 1 cm
constexpr double kMaxForwardM = 1000.0;     // bounds the step loop of one forward() call
constexpr double kScanPeriodS = 0.1;
constexpr double kHalfDiagonalPx = 0.70711;  // a pixel's centre to its corner, rounded up
// The clearance map (centre-to-centre EDT minus half a pixel) is at most this far above the exact
// centre-to-square distance: sqrt(2) - 1/2 - 1/sqrt(2), rounded up.
constexpr double kClearanceSlackPx = 0.20711;
constexpr int kMaxSampleTries = 1'000'000;
constexpr double kDriveStepM = 0.01;      // drive() checks fits() at least every 1 cm ...
constexpr double kDriveStepRad = 0.02;    // ... and every 0.02 rad of an arc
constexpr double kMaxDriveDtS = 10.0;     // bounds the sub-step loop of one drive() call
// Tags the physics stream's seed so it differs from the discrete stream's for the same seed.
constexpr std::uint32_t kPhysicsStreamTag = 0x70687973;  // "phys"

void require(bool ok, const std::string& key, double value, const std::string& rule) {
  if (ok) return;
  std::ostringstream msg;
  msg << "WorldSim: " << key << " = " << value << ": " << rule;
  throw std::invalid_argument(msg.str());
}

// Row-major index into an unpadded image of `width` columns.
std::size_t image_index(int col, int row, int width) {
  return static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
         static_cast<std::size_t>(col);
}

bool finite_at_least(double v, double lo) { return std::isfinite(v) && v >= lo; }
bool probability(double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; }

void validate(const SimParams& p) {
  require(std::isfinite(p.robot_radius_m) && p.robot_radius_m > 0.0, "robot_radius_m",
          p.robot_radius_m, "must be finite and > 0");
  const LidarParams& l = p.lidar;
  require(l.beams >= 4, "lidar.beams", l.beams, "must be >= 4");
  require(finite_at_least(l.range_min_m, 0.0), "lidar.range_min_m", l.range_min_m,
          "must be finite and >= 0");
  require(std::isfinite(l.range_max_m) && l.range_max_m > l.range_min_m, "lidar.range_max_m",
          l.range_max_m, "must be finite and > lidar.range_min_m");
  require(finite_at_least(l.range_noise_sigma_m, 0.0), "lidar.range_noise_sigma_m",
          l.range_noise_sigma_m, "must be finite and >= 0");
  require(probability(l.dropout_probability), "lidar.dropout_probability", l.dropout_probability,
          "must be in [0, 1]");
  const ActionNoiseParams& n = p.noise;
  require(finite_at_least(n.forward_fraction_sigma, 0.0), "noise.forward_fraction_sigma",
          n.forward_fraction_sigma, "must be finite and >= 0");
  require(finite_at_least(n.pivot_sigma_rad, 0.0), "noise.pivot_sigma_rad", n.pivot_sigma_rad,
          "must be finite and >= 0");
  require(finite_at_least(n.yaw_drift_sigma_rad_per_m, 0.0), "noise.yaw_drift_sigma_rad_per_m",
          n.yaw_drift_sigma_rad_per_m, "must be finite and >= 0");
  const PhysicsParams& ph = p.physics;
  // The upper bounds keep the sub-step count of one drive() call bounded.
  require(ph.max_linear_mps > 0.0 && ph.max_linear_mps <= 100.0, "physics.max_linear_mps",
          ph.max_linear_mps, "must be in (0, 100]");
  require(ph.max_angular_radps > 0.0 && ph.max_angular_radps <= 100.0,
          "physics.max_angular_radps", ph.max_angular_radps, "must be in (0, 100]");
  require(finite_at_least(ph.wheel_lag_s, 0.0), "physics.wheel_lag_s", ph.wheel_lag_s,
          "must be finite and >= 0");
  require(finite_at_least(ph.step_fraction_sigma, 0.0), "physics.step_fraction_sigma",
          ph.step_fraction_sigma, "must be finite and >= 0");
  require(finite_at_least(ph.step_turn_fraction_sigma, 0.0), "physics.step_turn_fraction_sigma",
          ph.step_turn_fraction_sigma, "must be finite and >= 0");
  require(finite_at_least(ph.linear_slip_sigma, 0.0), "physics.linear_slip_sigma",
          ph.linear_slip_sigma, "must be finite and >= 0");
  require(finite_at_least(ph.angular_slip_sigma, 0.0), "physics.angular_slip_sigma",
          ph.angular_slip_sigma, "must be finite and >= 0");
  require(std::isfinite(ph.slip_time_s) && ph.slip_time_s > 0.0, "physics.slip_time_s",
          ph.slip_time_s, "must be finite and > 0");
  require(finite_at_least(ph.yaw_drift_sigma_rad_per_m, 0.0), "physics.yaw_drift_sigma_rad_per_m",
          ph.yaw_drift_sigma_rad_per_m, "must be finite and >= 0");
  require(probability(p.invisible_fraction), "invisible_fraction", p.invisible_fraction,
          "must be in [0, 1]");
  require(finite_at_least(p.invisible_max_area_m2, 0.0), "invisible_max_area_m2",
          p.invisible_max_area_m2, "must be finite and >= 0");
}

void validate(const WorldMap& w) {
  require(w.width > 0, "world width", w.width, "must be > 0 pixels");
  require(w.height > 0, "world height", w.height, "must be > 0 pixels");
  const double expected = static_cast<double>(w.width) * static_cast<double>(w.height);
  require(static_cast<double>(w.cells.size()) == expected, "world cells",
          static_cast<double>(w.cells.size()), "must hold width x height cells");
  require(std::isfinite(w.meta.resolution_m) && w.meta.resolution_m > 0.0, "world resolution_m",
          w.meta.resolution_m, "must be finite and > 0");
  require(w.meta.origin.allFinite(), "world origin", w.meta.origin.norm(), "must be finite");
}

// Squared distance from point p to the closed unit pixel square with corner (col, row).
double square_distance2(const Eigen::Vector2d& p, int col, int row) {
  const double dx = std::max({static_cast<double>(col) - p.x(), 0.0, p.x() - (col + 1.0)});
  const double dy = std::max({static_cast<double>(row) - p.y(), 0.0, p.y() - (row + 1.0)});
  return dx * dx + dy * dy;
}

// sin(x) / x, accurate near 0: the chord of an arc of length 1 turning by 2x is sinc(x).
double sinc(double x) {
  if (std::abs(x) < 1e-4) return 1.0 - x * x / 6.0;
  return std::sin(x) / x;
}

double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

}  // namespace

WorldSim::WorldSim(const WorldMap& world, const SimParams& params, std::uint64_t seed)
    : world_((validate(world), validate(params), world)), params_(params), rng_(seed) {
  radius_px_ = params_.robot_radius_m / world_.meta.resolution_m;
  padded_width_ = world_.width + 2;
  build_grid();
  hide_small_obstacles();
  build_clearance();
  check_room();
  std::seed_seq physics_seed{static_cast<std::uint32_t>(seed),
                             static_cast<std::uint32_t>(seed >> 32), kPhysicsStreamTag};
  physics_rng_.seed(physics_seed);
  // The slip starts in its stationary distribution, as if the robot had been driving for a while.
  linear_slip_ = params_.physics.linear_slip_sigma * physics_normal_(physics_rng_);
  angular_slip_ = params_.physics.angular_slip_sigma * physics_normal_(physics_rng_);
  const int beams = params_.lidar.beams;
  beam_cos_.resize(static_cast<std::size_t>(beams));
  beam_sin_.resize(static_cast<std::size_t>(beams));
  for (int i = 0; i < beams; ++i) {
    const double a = 2.0 * std::numbers::pi * i / beams;
    beam_cos_[static_cast<std::size_t>(i)] = std::cos(a);
    beam_sin_[static_cast<std::size_t>(i)] = std::sin(a);
  }
}

std::size_t WorldSim::padded_index(int col, int row) const {
  return static_cast<std::size_t>(row + 1) * static_cast<std::size_t>(padded_width_) +
         static_cast<std::size_t>(col + 1);
}

void WorldSim::build_grid() {
  const auto padded_height = static_cast<std::size_t>(world_.height + 2);
  grid_.assign(padded_height * static_cast<std::size_t>(padded_width_), Space::kSolid);
  for (int row = 0; row < world_.height; ++row) {
    for (int col = 0; col < world_.width; ++col) {
      if (world_.at(row, col) == Cell::kFree) grid_[padded_index(col, row)] = Space::kFree;
    }
  }
}

// Picks round(fraction x count) of the small occupied blobs with a partial Fisher-Yates shuffle
// over their labels, which label_components_8 numbers in a fixed scan order (OpenCV's, which this
// code used before): the choice depends only on the world, the params and the seed.
void WorldSim::hide_small_obstacles() {
  if (params_.invisible_fraction <= 0.0) return;
  std::vector<std::uint8_t> occupied(image_index(0, world_.height, world_.width), 0);
  for (int row = 0; row < world_.height; ++row) {
    for (int col = 0; col < world_.width; ++col) {
      if (world_.at(row, col) == Cell::kOccupied) occupied[image_index(col, row, world_.width)] = 1;
    }
  }
  const ComponentLabels blobs = label_components_8(occupied, world_.width, world_.height);
  const int count = blobs.count() + 1;  // labels, with the background's 0
  const double pixel_area_m2 = world_.meta.resolution_m * world_.meta.resolution_m;
  std::vector<int> small;
  for (int label = 1; label < count; ++label) {
    if (blobs.area_px[static_cast<std::size_t>(label)] * pixel_area_m2 <=
        params_.invisible_max_area_m2) {
      small.push_back(label);
    }
  }
  const auto hidden_count = static_cast<std::size_t>(
      std::lround(params_.invisible_fraction * static_cast<double>(small.size())));
  std::vector<std::uint8_t> hidden(static_cast<std::size_t>(count), 0);
  for (std::size_t i = 0; i < hidden_count; ++i) {
    std::uniform_int_distribution<std::size_t> pick(i, small.size() - 1);
    std::swap(small[i], small[pick(rng_)]);
    hidden[static_cast<std::size_t>(small[i])] = 1;
  }
  for (int row = 0; row < world_.height; ++row) {
    for (int col = 0; col < world_.width; ++col) {
      const std::int32_t label = blobs.labels[image_index(col, row, world_.width)];
      if (hidden[static_cast<std::size_t>(label)] != 0) {
        grid_[padded_index(col, row)] = Space::kHidden;
      }
    }
  }
}

// distance_to_zero is the exact centre-to-centre EDT; minus half a pixel it is the distance to
// the nearest obstacle pixel's edge, exact along the axes (see kClearanceSlackPx).
// The solid ring round the image makes everything outside an obstacle.
void WorldSim::build_clearance() {
  const int padded_height = world_.height + 2;
  std::vector<std::uint8_t> free_mask(grid_.size());
  for (std::size_t i = 0; i < grid_.size(); ++i) {
    free_mask[i] = grid_[i] == Space::kFree ? 1 : 0;
  }
  const std::vector<float> dist = distance_to_zero(free_mask, padded_width_, padded_height);
  clearance_px_.assign(grid_.size(), 0.0f);
  candidates_.clear();
  for (int row = 0; row < padded_height; ++row) {
    for (int col = 0; col < padded_width_; ++col) {
      const std::size_t i =
          static_cast<std::size_t>(row) * static_cast<std::size_t>(padded_width_) +
          static_cast<std::size_t>(col);
      if (grid_[i] != Space::kFree) continue;
      clearance_px_[i] = std::max(dist[i] - 0.5f, 0.0f);
      if (clearance_px_[i] + kHalfDiagonalPx >= radius_px_) {
        candidates_.push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
}

void WorldSim::check_room() const {
  for (const std::uint32_t i : candidates_) {
    const auto col = static_cast<int>(i % static_cast<std::uint32_t>(padded_width_)) - 1;
    const auto row = static_cast<int>(i / static_cast<std::uint32_t>(padded_width_)) - 1;
    if (fits_px({col + 0.5, row + 0.5})) return;
  }
  std::ostringstream msg;
  msg << "WorldSim: the world has no room for a robot of radius " << params_.robot_radius_m
      << " m";
  throw std::invalid_argument(msg.str());
}

const Pose2& WorldSim::pose() const { return pose_; }

void WorldSim::set_pose(const Pose2& p) {
  pose_ = p;
  pose_.yaw_rad = wrap_angle_rad(p.yaw_rad);
}

bool WorldSim::fits(double x_m, double y_m) const {
  return fits_px(world_.pixel_of({x_m, y_m}));
}

// The clearance map decides most queries; only points within about a pixel of the fit boundary
// need the exact test.
bool WorldSim::fits_px(const Eigen::Vector2d& p) const {
  if (!(p.x() >= 0.0 && p.x() < world_.width && p.y() >= 0.0 && p.y() < world_.height)) {
    return false;  // also NaN
  }
  const int col = static_cast<int>(p.x());
  const int row = static_cast<int>(p.y());
  const std::size_t i = padded_index(col, row);
  if (grid_[i] != Space::kFree) return false;
  const double off_px = (p - Eigen::Vector2d(col + 0.5, row + 0.5)).norm();
  const double map_px = clearance_px_[i];
  if (map_px - kClearanceSlackPx - off_px >= radius_px_) return true;
  if (map_px + off_px < radius_px_) return false;
  return fits_exact_px(p);
}

bool WorldSim::fits_exact_px(const Eigen::Vector2d& p) const {
  const double r = radius_px_;
  if (p.x() - r < 0.0 || p.x() + r > world_.width || p.y() - r < 0.0 ||
      p.y() + r > world_.height) {
    return false;
  }
  const int col_lo = static_cast<int>(std::floor(p.x() - r));
  const int col_hi = std::min(static_cast<int>(std::floor(p.x() + r)), world_.width - 1);
  const int row_lo = static_cast<int>(std::floor(p.y() - r));
  const int row_hi = std::min(static_cast<int>(std::floor(p.y() + r)), world_.height - 1);
  for (int row = row_lo; row <= row_hi; ++row) {
    for (int col = col_lo; col <= col_hi; ++col) {
      if (grid_[padded_index(col, row)] != Space::kFree && square_distance2(p, col, row) < r * r) {
        return false;
      }
    }
  }
  return true;
}

WorldSim::Obstacle WorldSim::obstacle_at(double x_m, double y_m) const {
  const Eigen::Vector2d p = world_.pixel_of({x_m, y_m});
  if (!(p.x() >= 0.0 && p.x() < world_.width && p.y() >= 0.0 && p.y() < world_.height)) return Obstacle::kVisible;
  switch (grid_[padded_index(static_cast<int>(p.x()), static_cast<int>(p.y()))]) {
    case Space::kFree: return Obstacle::kNone;
    case Space::kHidden: return Obstacle::kHidden;
    case Space::kSolid: return Obstacle::kVisible;
  }
  return Obstacle::kVisible;
}

double WorldSim::clearance_m(double x_m, double y_m) const {
  const Eigen::Vector2d p = world_.pixel_of({x_m, y_m});
  if (!(p.x() >= 0.0 && p.x() < world_.width && p.y() >= 0.0 && p.y() < world_.height)) {
    return 0.0;
  }
  const std::size_t i = padded_index(static_cast<int>(p.x()), static_cast<int>(p.y()));
  return clearance_px_[i] * world_.meta.resolution_m;
}

// Amanatides-Woo traversal in pixel units: `dir` is a unit vector in (col, row), t the distance
// travelled in pixels. Returns the distance to the edge of the first solid pixel, 0 when the start
// is inside one (or outside the image), +inf past max_px. The solid ring ends every ray.
double WorldSim::cast_px(const Eigen::Vector2d& start, const Eigen::Vector2d& dir,
                         double max_px) const {
  if (!(start.x() >= 0.0 && start.x() < world_.width && start.y() >= 0.0 &&
        start.y() < world_.height)) {
    return 0.0;
  }
  const int col = static_cast<int>(start.x());
  const int row = static_cast<int>(start.y());
  std::ptrdiff_t i = static_cast<std::ptrdiff_t>(padded_index(col, row));
  if (grid_[static_cast<std::size_t>(i)] == Space::kSolid) return 0.0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::ptrdiff_t step_col = dir.x() > 0.0 ? 1 : -1;
  const std::ptrdiff_t step_row = dir.y() > 0.0 ? padded_width_ : -padded_width_;
  const double delta_col = dir.x() != 0.0 ? 1.0 / std::abs(dir.x()) : kInf;
  const double delta_row = dir.y() != 0.0 ? 1.0 / std::abs(dir.y()) : kInf;
  double next_col = dir.x() > 0.0 ? (col + 1.0 - start.x()) * delta_col
                                  : (dir.x() < 0.0 ? (start.x() - col) * delta_col : kInf);
  double next_row = dir.y() > 0.0 ? (row + 1.0 - start.y()) * delta_row
                                  : (dir.y() < 0.0 ? (start.y() - row) * delta_row : kInf);
  while (true) {
    double t = 0.0;
    if (next_col < next_row) {
      t = next_col;
      next_col += delta_col;
      i += step_col;
    } else {
      t = next_row;
      next_row += delta_row;
      i += step_row;
    }
    if (t > max_px) return kInf;
    if (grid_[static_cast<std::size_t>(i)] == Space::kSolid) return t;
  }
}

void WorldSim::scan(Scan& out) {
  const LidarParams& lidar = params_.lidar;
  const auto beams = static_cast<std::size_t>(lidar.beams);
  if (out.angles_rad.size() != beams) {
    out.angles_rad.resize(beams);
    for (std::size_t b = 0; b < beams; ++b) {
      out.angles_rad[b] = static_cast<float>(2.0 * std::numbers::pi * static_cast<double>(b) /
                                             static_cast<double>(beams));
    }
  }
  out.ranges_m.resize(beams);
  out.range_min_m = lidar.range_min_m;
  out.range_max_m = lidar.range_max_m;
  out.stamp_s = static_cast<double>(scans_taken_++) * kScanPeriodS;

  const double res = world_.meta.resolution_m;
  const Eigen::Vector2d start = world_.pixel_of(pose_.position_m);
  const double rel = pose_.yaw_rad - world_.meta.origin.z();  // robot yaw in the image frame
  const double c = std::cos(rel), s = std::sin(rel);
  const double max_px = lidar.range_max_m / res;
  for (std::size_t b = 0; b < beams; ++b) {
    const double along_u = c * beam_cos_[b] - s * beam_sin_[b];
    const double along_v = s * beam_cos_[b] + c * beam_sin_[b];
    const double t_px = cast_px(start, {along_u, -along_v}, max_px);  // rows grow downwards
    const double noise = normal_(rng_);
    const bool dropped = uniform_(rng_) < lidar.dropout_probability;
    float range = 0.0f;
    if (dropped) {
      range = std::numeric_limits<float>::quiet_NaN();
    } else if (std::isinf(t_px)) {
      range = std::numeric_limits<float>::infinity();
    } else if (t_px > 0.0) {
      range = static_cast<float>(std::max(t_px * res + lidar.range_noise_sigma_m * noise, 0.0));
    }
    out.ranges_m[b] = range;
  }
}

MoveResult WorldSim::forward(double distance_m) {
  if (!std::isfinite(distance_m)) return {};
  const ActionNoiseParams& noise = params_.noise;
  const double commanded = std::clamp(distance_m, -kMaxForwardM, kMaxForwardM);
  const double actual = commanded * (1.0 + noise.forward_fraction_sigma * normal_(rng_));
  const double drift_rad =
      noise.yaw_drift_sigma_rad_per_m * std::sqrt(std::abs(actual)) * normal_(rng_);
  if (!fits(pose_.x(), pose_.y())) return {0.0, true};
  const auto steps = static_cast<int>(std::ceil(std::abs(actual) / kMaxStepM));
  if (steps == 0) return {};
  const double step_m = actual / steps;
  const double yaw0 = pose_.yaw_rad;
  Eigen::Vector2d position = pose_.position_m;
  for (int k = 0; k < steps; ++k) {
    const double heading = yaw0 + drift_rad * (k + 0.5) / steps;
    const Eigen::Vector2d next =
        position + step_m * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    if (!fits(next.x(), next.y())) {
      pose_.position_m = position;
      pose_.yaw_rad = wrap_angle_rad(yaw0 + drift_rad * k / steps);
      return {step_m * k, true, drift_rad * k / steps};
    }
    position = next;
  }
  pose_.position_m = position;
  pose_.yaw_rad = wrap_angle_rad(yaw0 + drift_rad);
  return {actual, false, drift_rad};
}

void WorldSim::pivot(double angle_rad) {
  if (!std::isfinite(angle_rad)) return;
  const double noise =
      params_.noise.pivot_sigma_rad * std::abs(angle_rad) / (std::numbers::pi / 2.0) * normal_(rng_);
  pose_.yaw_rad = wrap_angle_rad(pose_.yaw_rad + angle_rad + noise);
}

// The exact response of a first-order lag to a command held over dt: no overshoot for any dt.
void WorldSim::update_wheels(double linear_mps, double angular_radps, double dt_s) {
  const PhysicsParams& ph = params_.physics;
  const double v = std::clamp(finite_or_zero(linear_mps), -ph.max_linear_mps, ph.max_linear_mps);
  const double w =
      std::clamp(finite_or_zero(angular_radps), -ph.max_angular_radps, ph.max_angular_radps);
  const double keep = ph.wheel_lag_s > 0.0 ? std::exp(-dt_s / ph.wheel_lag_s) : 0.0;
  wheels_.linear_mps = v + (wheels_.linear_mps - v) * keep;
  wheels_.angular_radps = w + (wheels_.angular_radps - w) * keep;
}

// The exact Ornstein-Uhlenbeck step, so the stationary sigma does not depend on dt.
void WorldSim::update_slip(double dt_s) {
  const PhysicsParams& ph = params_.physics;
  const double keep = std::exp(-dt_s / ph.slip_time_s);
  const double fresh = std::sqrt(1.0 - keep * keep);
  linear_slip_ = keep * linear_slip_ + ph.linear_slip_sigma * fresh * physics_normal_(physics_rng_);
  angular_slip_ =
      keep * angular_slip_ + ph.angular_slip_sigma * fresh * physics_normal_(physics_rng_);
}

MoveResult WorldSim::drive(double linear_mps, double angular_radps, double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return {};
  dt_s = std::min(dt_s, kMaxDriveDtS);
  const PhysicsParams& ph = params_.physics;
  update_wheels(linear_mps, angular_radps, dt_s);
  update_slip(dt_s);
  const double step_error = ph.step_fraction_sigma * physics_normal_(physics_rng_);
  const double turn_error = ph.step_turn_fraction_sigma * physics_normal_(physics_rng_);
  const double drift_draw = physics_normal_(physics_rng_);
  const double distance_m = wheels_.linear_mps * dt_s * (1.0 + linear_slip_ + step_error);
  const double turn_rad = wheels_.angular_radps * dt_s * (1.0 + angular_slip_ + turn_error) +
                          ph.yaw_drift_sigma_rad_per_m * std::sqrt(std::abs(distance_m)) *
                              drift_draw;

  const double yaw0 = pose_.yaw_rad;
  const Eigen::Vector2d start = pose_.position_m;
  // The point a fraction f along the arc: a chord of length f d sinc(f turn / 2) along the
  // mean heading.
  const auto along = [&](double f) {
    const double half = 0.5 * f * turn_rad;
    const double chord = f * distance_m * sinc(half);
    return Eigen::Vector2d(start + chord * Eigen::Vector2d(std::cos(yaw0 + half),
                                                           std::sin(yaw0 + half)));
  };
  MoveResult result{distance_m, false, turn_rad};
  const bool moves = distance_m != 0.0;
  if (moves && !fits(start.x(), start.y())) {
    result = {0.0, true, turn_rad};
  } else if (moves) {
    const auto steps = static_cast<int>(std::max(std::ceil(std::abs(distance_m) / kDriveStepM),
                                                 std::ceil(std::abs(turn_rad) / kDriveStepRad)));
    Eigen::Vector2d position = start;
    for (int k = 1; k <= steps; ++k) {
      const Eigen::Vector2d next = along(static_cast<double>(k) / steps);
      if (!fits(next.x(), next.y())) {
        result = {distance_m * (k - 1) / steps, true, turn_rad};
        break;
      }
      position = next;
    }
    pose_.position_m = position;
  }
  if (result.collided) wheels_.linear_mps = 0.0;
  pose_.yaw_rad = wrap_angle_rad(yaw0 + turn_rad);
  return result;
}

const WheelSpeeds& WorldSim::wheel_speeds() const { return wheels_; }
std::mt19937_64& WorldSim::physics_rng() { return physics_rng_; }

// Rejection sampling from the candidate pixels, a superset of the fit region made of whole pixels
// of equal area, so accepted points are uniform over the fit region.
Pose2 WorldSim::sample_free_pose(std::mt19937_64& rng) const {
  std::uniform_int_distribution<std::size_t> pick(0, candidates_.size() - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> yaw(-std::numbers::pi, std::numbers::pi);
  const auto width = static_cast<std::uint32_t>(padded_width_);
  for (int attempt = 0; attempt < kMaxSampleTries; ++attempt) {
    const std::uint32_t i = candidates_[pick(rng)];
    const double col = static_cast<double>(i % width) - 1.0 + unit(rng);
    const double row = static_cast<double>(i / width) - 1.0 + unit(rng);
    const double yaw_rad = yaw(rng);
    if (!fits_px({col, row})) continue;
    const Eigen::Vector2d xy = world_.world_of({col, row});
    return Pose2(xy.x(), xy.y(), yaw_rad);
  }
  throw std::runtime_error("WorldSim::sample_free_pose: no fitting pose in a million draws");
}

std::vector<Eigen::Vector2d> WorldSim::fitting_points_in(const Eigen::Vector2d& min_m,
                                                         const Eigen::Vector2d& max_m) const {
  std::vector<Eigen::Vector2d> points;
  if (!(min_m.x() <= max_m.x() && min_m.y() <= max_m.y())) return points;
  // The box's pixel bounding box (the map may be rotated against the world).
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Eigen::Vector2d& corner : {min_m, max_m, Eigen::Vector2d(min_m.x(), max_m.y()),
                                       Eigen::Vector2d(max_m.x(), min_m.y())}) {
    const Eigen::Vector2d p = world_.pixel_of(corner);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const int col_lo = static_cast<int>(std::floor(std::clamp(lo.x(), 0.0, 1.0 * world_.width)));
  const int col_hi = static_cast<int>(std::ceil(std::clamp(hi.x(), 0.0, 1.0 * world_.width)));
  const int row_lo = static_cast<int>(std::floor(std::clamp(lo.y(), 0.0, 1.0 * world_.height)));
  const int row_hi = static_cast<int>(std::ceil(std::clamp(hi.y(), 0.0, 1.0 * world_.height)));
  for (int row = row_lo; row < row_hi; ++row) {
    for (int col = col_lo; col < col_hi; ++col) {
      const Eigen::Vector2d centre_px(col + 0.5, row + 0.5);
      const Eigen::Vector2d xy = world_.world_of(centre_px);
      const bool inside = (xy.array() >= min_m.array()).all() && (xy.array() <= max_m.array()).all();
      if (inside && fits_px(centre_px)) points.push_back(xy);
    }
  }
  return points;
}

std::mt19937_64& WorldSim::rng() { return rng_; }
const WorldMap& WorldSim::world() const { return world_; }
const SimParams& WorldSim::params() const { return params_; }

}  // namespace cmn
