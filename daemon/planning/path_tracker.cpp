#include "daemon/planning/path_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;

double wrap(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

double dist(const PathPoint& p, const TrackerPose& q) { return std::hypot(p.x_m - q.x_m, p.y_m - q.y_m); }

void require_pos(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string("path tracker: ") + name + " must be > 0, got " + std::to_string(v));
  }
}
void require_nonneg(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string("path tracker: ") + name + " must be >= 0, got " + std::to_string(v));
  }
}

// The point of the path the robot is closest to (segments, not only vertices), as the index of
// the segment's start and the fraction along it.
struct Closest {
  std::size_t segment = 0;
  double t = 0.0;
};

Closest closest_on_path(std::span<const PathPoint> path, const TrackerPose& pose) {
  Closest best;
  double best_d2 = 1e300;
  if (path.size() == 1) return best;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const double ax = path[i].x_m, ay = path[i].y_m;
    const double dx = path[i + 1].x_m - ax, dy = path[i + 1].y_m - ay;
    const double len2 = dx * dx + dy * dy;
    const double t = len2 > 0.0 ? std::clamp(((pose.x_m - ax) * dx + (pose.y_m - ay) * dy) / len2, 0.0, 1.0) : 0.0;
    const double px = ax + t * dx - pose.x_m, py = ay + t * dy - pose.y_m;
    const double d2 = px * px + py * py;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = {i, t};
    }
  }
  return best;
}

PathPoint point_at(std::span<const PathPoint> path, const Closest& c) {
  if (c.segment + 1 >= path.size()) return path.back();
  const PathPoint& a = path[c.segment];
  const PathPoint& b = path[c.segment + 1];
  return {a.x_m + c.t * (b.x_m - a.x_m), a.y_m + c.t * (b.y_m - a.y_m)};
}

double remaining_length(std::span<const PathPoint> path, const Closest& c) {
  if (path.size() < 2) return 0.0;
  const PathPoint from = point_at(path, c);
  double len = std::hypot(path[c.segment + 1].x_m - from.x_m, path[c.segment + 1].y_m - from.y_m);
  for (std::size_t i = c.segment + 1; i + 1 < path.size(); ++i) {
    len += std::hypot(path[i + 1].x_m - path[i].x_m, path[i + 1].y_m - path[i].y_m);
  }
  return len;
}

// The thesis's lookahead: the last point of the path within r of the robot, r growing.
PathPoint thesis_lookahead(std::span<const PathPoint> path, const TrackerPose& pose, const PathTrackerParams& p,
                           double& r_out) {
  // The thesis code drops the path's leading points within 0.15 m first: otherwise the point the
  // robot stands on is the lookahead, its bearing is noise, and the robot spins on the spot.
  // The thesis plans from the pixel nearest the robot, so its path never starts behind it; ours
  // starts at a cell centre that can be behind, so the path begins at the closest segment.
  std::size_t first = closest_on_path(path, pose).segment;
  if (first + 1 < path.size() && closest_on_path(path, pose).t > 0.0) ++first;
  while (first + 1 < path.size() && dist(path[first], pose) < p.thesis_drop_within_m) ++first;
  path = path.subspan(first);
  double r = p.thesis_min_lookahead_m;
  while (true) {
    for (std::size_t i = path.size(); i-- > 0;) {
      if (dist(path[i], pose) < r) {
        r_out = r;
        return path[i];
      }
    }
    if (r >= p.thesis_max_lookahead_m) break;
    r = std::min(r * p.thesis_lookahead_growth, p.thesis_max_lookahead_m);
  }
  // Nothing within the largest radius (the estimate jumped away from the path): steer at the
  // path's nearest vertex, as the thesis's guarantee assumes the path starts beside the robot.
  std::size_t nearest = 0;
  for (std::size_t i = 1; i < path.size(); ++i)
    if (dist(path[i], pose) < dist(path[nearest], pose)) nearest = i;
  r_out = dist(path[nearest], pose);
  return path[nearest];
}

// RPP's carrot: the first point along the path, from the closest one on, at least L away.
PathPoint carrot(std::span<const PathPoint> path, const TrackerPose& pose, const Closest& c, double L) {
  PathPoint prev = point_at(path, c);
  if (dist(prev, pose) >= L) return prev;
  for (std::size_t i = c.segment + 1; i < path.size(); ++i) {
    const PathPoint& next = path[i];
    if (dist(next, pose) >= L) {
      // Where the segment prev -> next crosses the circle of radius L (prev is inside it).
      const double dx = next.x_m - prev.x_m, dy = next.y_m - prev.y_m;
      const double fx = prev.x_m - pose.x_m, fy = prev.y_m - pose.y_m;
      const double a = dx * dx + dy * dy, b = 2.0 * (fx * dx + fy * dy), cc = fx * fx + fy * fy - L * L;
      const double disc = std::max(0.0, b * b - 4.0 * a * cc);
      const double t = a > 0.0 ? std::clamp((-b + std::sqrt(disc)) / (2.0 * a), 0.0, 1.0) : 1.0;
      return {prev.x_m + t * dx, prev.y_m + t * dy};
    }
    prev = next;
  }
  return path.back();
}

}  // namespace

const char* tracker_kind_name(TrackerKind k) {
  switch (k) {
    case TrackerKind::kThesis: return "thesis";
    case TrackerKind::kRegulatedPurePursuit: return "rpp";
  }
  return "?";
}

void PathTrackerParams::validate() const {
  require_pos(max_linear_mps, "max_linear_mps");
  require_pos(max_angular_radps, "max_angular_radps");
  require_pos(thesis_min_lookahead_m, "thesis_min_lookahead_m");
  require_pos(thesis_max_lookahead_m, "thesis_max_lookahead_m");
  if (thesis_max_lookahead_m < thesis_min_lookahead_m) {
    throw std::invalid_argument("path tracker: thesis_max_lookahead_m must be >= thesis_min_lookahead_m");
  }
  if (!(thesis_lookahead_growth > 1.0) || !std::isfinite(thesis_lookahead_growth)) {
    throw std::invalid_argument("path tracker: thesis_lookahead_growth must be > 1");
  }
  require_nonneg(thesis_drop_within_m, "thesis_drop_within_m");
  require_nonneg(k_p, "k_p");
  require_nonneg(k_f, "k_f");
  require_nonneg(k_e, "k_e");
  require_nonneg(k_a, "k_a");
  require_pos(lookahead_m, "lookahead_m");
  require_pos(lookahead_time_s, "lookahead_time_s");
  require_pos(min_lookahead_m, "min_lookahead_m");
  require_pos(max_lookahead_m, "max_lookahead_m");
  if (max_lookahead_m < min_lookahead_m) throw std::invalid_argument("path tracker: max_lookahead_m must be >= min_lookahead_m");
  if (!(rotate_to_heading_min_angle_rad > 0.0 && rotate_to_heading_min_angle_rad <= kPi)) {
    throw std::invalid_argument("path tracker: rotate_to_heading_min_angle_rad must be in (0, pi]");
  }
  require_pos(rotate_to_heading_radps, "rotate_to_heading_radps");
  require_nonneg(regulated_min_radius_m, "regulated_min_radius_m");
  require_nonneg(regulated_min_speed_mps, "regulated_min_speed_mps");
  require_nonneg(obstacle_scaling_dist_m, "obstacle_scaling_dist_m");
  require_nonneg(approach_scaling_dist_m, "approach_scaling_dist_m");
  require_nonneg(min_approach_linear_mps, "min_approach_linear_mps");
}

TrackerOutput track_path(std::span<const PathPoint> path, const TrackerPose& pose, const PathTrackerParams& p,
                         double speed_mps, double clearance_m) {
  TrackerOutput out;
  if (path.empty() || !std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_rad)) return out;
  for (const PathPoint& q : path)
    if (!std::isfinite(q.x_m) || !std::isfinite(q.y_m)) return out;
  const Closest c = closest_on_path(path, pose);
  out.remaining_m = remaining_length(path, c);

  if (p.kind == TrackerKind::kThesis) {
    double r = 0.0;
    out.lookahead = thesis_lookahead(path, pose, p, r);
    out.lookahead_m = dist(out.lookahead, pose);
    const double beta = wrap(std::atan2(out.lookahead.y_m - pose.y_m, out.lookahead.x_m - pose.x_m) - pose.yaw_rad);
    out.angular_radps = std::clamp(p.k_p * beta, -p.max_angular_radps, p.max_angular_radps);
    out.linear_mps = std::clamp(p.k_f * std::pow(1.0 - std::abs(beta / kPi), p.k_e) + p.k_a, 0.0, p.max_linear_mps);
    return out;
  }

  const double L = p.velocity_scaled_lookahead
                       ? std::clamp(std::abs(std::isfinite(speed_mps) ? speed_mps : 0.0) * p.lookahead_time_s,
                                    p.min_lookahead_m, p.max_lookahead_m)
                       : p.lookahead_m;
  out.lookahead = carrot(path, pose, c, L);
  out.lookahead_m = dist(out.lookahead, pose);
  // The carrot in the robot frame.
  const double dx = out.lookahead.x_m - pose.x_m, dy = out.lookahead.y_m - pose.y_m;
  const double cy = std::cos(pose.yaw_rad), sy = std::sin(pose.yaw_rad);
  const double lx = cy * dx + sy * dy, ly = -sy * dx + cy * dy;
  const double bearing = std::atan2(ly, lx);
  if (out.lookahead_m < 1e-6) return out;  // on the end of the path: stop
  if (std::abs(bearing) > p.rotate_to_heading_min_angle_rad) {
    out.rotating_to_heading = true;
    out.angular_radps = std::copysign(std::min(p.rotate_to_heading_radps, p.max_angular_radps), bearing);
    return out;
  }
  const double curvature = 2.0 * ly / (out.lookahead_m * out.lookahead_m);
  double v = p.max_linear_mps;
  // Curvature regulation: slow on tight turns.
  const double radius = std::abs(curvature) > 1e-9 ? 1.0 / std::abs(curvature) : 1e300;
  if (radius < p.regulated_min_radius_m) v *= radius / p.regulated_min_radius_m;
  // Proximity regulation: slow near what the sensors see.
  if (std::isfinite(clearance_m) && clearance_m < p.obstacle_scaling_dist_m && p.obstacle_scaling_dist_m > 0.0) {
    v *= std::max(0.0, clearance_m) / p.obstacle_scaling_dist_m;
  }
  v = std::max(v, std::min(p.regulated_min_speed_mps, p.max_linear_mps));
  // Approach: slow down over the last stretch, never below the approach minimum.
  if (out.remaining_m < p.approach_scaling_dist_m && p.approach_scaling_dist_m > 0.0) {
    v = std::max(std::min(v, p.max_linear_mps * out.remaining_m / p.approach_scaling_dist_m),
                 std::min(p.min_approach_linear_mps, p.max_linear_mps));
  }
  double w = v * curvature;
  if (std::abs(w) > p.max_angular_radps) {  // keep the arc: slow down instead of cutting it
    v *= p.max_angular_radps / std::abs(w);
    w = std::copysign(p.max_angular_radps, w);
  }
  out.linear_mps = v;
  out.angular_radps = w;
  return out;
}

}  // namespace cmn
