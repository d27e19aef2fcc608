#include "daemon/continuous_navigator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;
// Added to the robot's radius for the corridor ahead, as the obstacle stop's default margin.
constexpr double kCorridorMarginM = 0.03;

void require_pos(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw std::invalid_argument(std::string("continuous navigator: ") + name + " must be > 0, got " + std::to_string(v));
  }
}

bool valid_return(const Scan& scan, std::size_t k) {
  const float r = scan.ranges_m[k];
  return std::isfinite(r) && std::isfinite(scan.angles_rad[k]) && r > 0.0f && r >= scan.range_min_m &&
         r <= scan.range_max_m;
}

// How far the robot can go straight on (infinity when nothing is seen): the nearest valid return
// within `half_angle` of straight ahead, and the nearest one ahead inside the footprint's corridor
// (|left| <= half_width_m), by its distance forward. The corridor is what the control loop's
// obstacle stop holds the robot on (rt/obstacle_stop.hpp): on wrs20_arena (cmn-sim --seed 91)
// chair legs 0.6 rad off the nose, outside the cone, held it for 2,500 steps while exploring
// drove it forward into them.
double clearance_ahead(const Scan& scan, double half_angle, double half_width_m) {
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  for (std::size_t k = 0; k < n; ++k) {
    if (!valid_return(scan, k)) continue;
    const double a = wrap_angle_rad(scan.angles_rad[k]);
    const double r = scan.ranges_m[k];
    if (std::abs(a) <= half_angle) best = std::min(best, r);
    const double forward = r * std::cos(a);
    if (forward > 0.0 && std::abs(r * std::sin(a)) <= half_width_m) best = std::min(best, forward);
  }
  return best;
}

}  // namespace

ContinuousNavigatorParams with_scale_of(const NavigatorParams& navigation) {
  ContinuousNavigatorParams p;
  const ScaleBankParams& s = navigation.scale;
  const bool range = s.min_m_per_cell != ScaleBankParams::kUnsetScale && s.max_m_per_cell != ScaleBankParams::kUnsetScale;
  p.filter.scale_min_m_per_cell = range ? s.min_m_per_cell : navigation.assumed_cell_m;
  p.filter.scale_max_m_per_cell = range ? s.max_m_per_cell : navigation.assumed_cell_m;
  p.robot_radius_m = navigation.robot_radius_m;
  return p;
}

const char* continuous_mode_name(ContinuousMode m) {
  switch (m) {
    case ContinuousMode::kLocalizing: return "localizing";
    case ContinuousMode::kNavigating: return "navigating";
    case ContinuousMode::kArrived: return "arrived";
    case ContinuousMode::kNoPath: return "no_path";
  }
  return "?";
}

void ContinuousNavigatorParams::validate() const {
  filter.validate();
  tracker.validate();
  if (!(update_min_d_m >= 0.0) || !std::isfinite(update_min_d_m)) {
    throw std::invalid_argument("continuous navigator: update_min_d_m must be >= 0");
  }
  if (!(update_min_a_rad >= 0.0) || !std::isfinite(update_min_a_rad)) {
    throw std::invalid_argument("continuous navigator: update_min_a_rad must be >= 0");
  }
  if (held_steps < 1 || !(held_goal_cells >= 0.0 && held_goal_cells <= 2.0)) {
    throw std::invalid_argument("continuous navigator: held_steps must be >= 1 and held_goal_cells in [0, 2]");
  }
  if (stuck_steps < 1 || blocked_memory_steps < 0 || turn_away_steps < 0) {
    throw std::invalid_argument("continuous navigator: stuck_steps must be >= 1, blocked_memory_steps and "
                                "turn_away_steps >= 0");
  }
  if (goal_radius_cells < 0 || goal_radius_cells > 10) {
    throw std::invalid_argument("continuous navigator: goal_radius_cells must be 0..10");
  }
  require_pos(explore_linear_mps, "explore_linear_mps");
  require_pos(robot_radius_m, "robot_radius_m");
  require_pos(explore_angular_radps, "explore_angular_radps");
  require_pos(explore_clearance_m, "explore_clearance_m");
  if (!(front_half_angle_rad > 0.0 && front_half_angle_rad <= kPi)) {
    throw std::invalid_argument("continuous navigator: front_half_angle_rad must be in (0, pi]");
  }
}

ContinuousNavigator::ContinuousNavigator(const CoarseMap& map, const ContinuousNavigatorParams& params,
                                         CellIndex goal, std::uint64_t seed)
    : map_(map), params_(params), goal_(goal), filter_(map, params.filter, seed), astar_(map) {
  params_.validate();
  set_goal(goal);
}

void ContinuousNavigator::set_goal(CellIndex goal) {
  if (!map_.is_free(goal)) {
    throw std::invalid_argument("continuous navigator: the goal (" + std::to_string(goal.row) + ", " +
                                std::to_string(goal.col) + ") is not a free cell of the map");
  }
  goal_ = goal;
  path_cells_.clear();
  path_m_.clear();
  planned_ = false;
}

void ContinuousNavigator::relocalize() {
  filter_.reset_uniform();
  filter_.forget_scans();
  started_ = false;
  stuck_count_ = turning_away_ = held_count_ = 0;
}

// Counts steps that commanded forward and did not move; on the stuck_steps-th the next cell of
// the path is blocked for a while and the planner is rebuilt without it.
void ContinuousNavigator::note_progress(const Pose2& odometry, const Scan& scan, ContinuousDecision& d) {
  ++step_;
  const double moved = (odometry.position_m - last_odom_.position_m).norm();
  last_odom_ = odometry;
  stuck_count_ = commanded_forward_ && moved < 0.01 ? stuck_count_ + 1 : 0;
  if (!planned_ || (odometry.position_m - held_anchor_.position_m).norm() >= 0.05) {
    held_anchor_ = odometry;
    held_count_ = 0;
  } else {
    ++held_count_;
  }
  d.held = held_count_ >= params_.held_steps;
  const std::size_t before = blocked_.size();
  std::erase_if(blocked_, [&](const Blocked& b) { return b.until_step <= step_; });
  bool rebuild = blocked_.size() != before;
  if (stuck_count_ >= params_.stuck_steps) {
    stuck_count_ = 0;
    d.stuck = true;
    turning_away_ = params_.turn_away_steps;
    if (planned_ && path_cells_.size() >= 2 && path_cells_[1] != goal_) {
      blocked_.push_back({path_cells_[1], step_ + params_.blocked_memory_steps});
      rebuild = true;
    }
  }
  if (rebuild) {
    CoarseMap m = map_;
    for (const Blocked& b : blocked_) m.set(b.cell, Cell::kOccupied);
    astar_ = AStar(m);
  }
  (void)scan;
}

void ContinuousNavigator::update_filter(const Pose2& odometry, const Scan& scan, ContinuousDecision& d) {
  if (!started_) {
    log_evidence_ = filter_.seed_from_scan(scan).log_mean_likelihood;
    injected_ = 0;
    started_ = true;
  } else {
    filter_.predict(last_update_odom_.between(odometry));
    log_evidence_ = filter_.measure(scan).log_mean_likelihood;
    injected_ = filter_.resample().injected;
  }
  filter_.remember_scan(scan, odometry);
  last_update_odom_ = odometry;
  d.filter_updated = true;
  estimate_ = filter_.estimate();
}

// The last word before an arrival (ParticleFilter::check_rivals): no other place explains the
// recent scans better, by the margin. Contested, the filter draws a share of its particles where
// the recent scans fit (rival_reseed_fraction), the step does not arrive, and the scans to come
// weigh the rivals; the next step at the goal checks again.
bool ContinuousNavigator::rivals_clear(ContinuousDecision& d) {
  const RivalCheck r = filter_.check_rivals(estimate_, last_update_odom_, true);
  d.rival = r;
  if (!r.contested) return true;
  estimate_ = filter_.estimate();
  d.estimate = estimate_;
  d.particles = filter_.size();
  return false;
}

// The estimate (map metres: x east, y north) carried forward by what odometry saw since the
// last update, and the filter's figures, into `d`.
void ContinuousNavigator::carry_estimate(const Pose2& odometry, ContinuousDecision& d) const {
  d.estimate = estimate_;
  d.particles = filter_.size();
  d.log_evidence = log_evidence_;
  d.injected = injected_;
  const double s = estimate_.best.scale_m_per_cell > 0.0 ? estimate_.best.scale_m_per_cell : 1.0;
  d.scale_m_per_cell = s;
  const Pose2 since = last_update_odom_.between(odometry);
  const Pose2 at_update(estimate_.best.x_cells * s, -estimate_.best.y_cells * s, estimate_.best.yaw_rad);
  const Pose2 now = at_update * since;
  d.pose = {now.x(), now.y(), now.yaw_rad};
  d.cell = {static_cast<int>(std::floor(-now.y() / s)), static_cast<int>(std::floor(now.x() / s))};
}

ContinuousDecision ContinuousNavigator::step(const Pose2& odometry, const Scan& scan) {
  ContinuousDecision d;
  const Pose2 delta = last_update_odom_.between(odometry);
  if (!started_ || delta.position_m.norm() >= params_.update_min_d_m || std::abs(delta.yaw_rad) >= params_.update_min_a_rad) {
    update_filter(odometry, scan, d);
  }
  carry_estimate(odometry, d);
  // No arrival on an estimate only odometry carried: near the goal every step is measured, and
  // arrival needs this step's scan to fit about as well as scans have been fitting. A robot
  // carried off as it reached the goal arrived there otherwise (cmn-sim --kidnap-at-step 50 on
  // wrs20_arena: 2 of 100 trials), and one scan that does not fit moves the filter's short-term
  // average by only alpha_fast of its fall.
  if (!d.filter_updated && chebyshev(d.cell, goal_) <= std::max(params_.goal_radius_cells, 1)) {
    update_filter(odometry, scan, d);
    carry_estimate(odometry, d);
  }
  const bool scan_agrees = d.filter_updated && log_evidence_ >= filter_.log_fit_slow() - params_.filter.lost_fit_nats;
  const bool may_arrive = estimate_.confident && scan_agrees;
  const double s = d.scale_m_per_cell;
  d.clearance_m = clearance_ahead(scan, params_.front_half_angle_rad, params_.robot_radius_m + kCorridorMarginM);
  const bool tight = estimate_.best.mass >= params_.filter.confident_mass &&
                     estimate_.best.position_std_cells <= params_.filter.confident_position_std_cells &&
                     estimate_.best.yaw_std_rad <= params_.filter.confident_yaw_std_rad;
  d.ambiguous = tight && estimate_.second_mass > params_.filter.confident_second_mass;
  note_progress(odometry, scan, d);
  commanded_forward_ = false;

  // Held short of the goal, facing it: as the discrete mode's arrive_when_goal_blocked, that is
  // there. Stuck pushing forward, it must be within a third of a cell of the goal cell (the
  // estimate itself may be half a cell off, and nothing says what holds it); held for
  // held_steps, within held_goal_cells, only with returns in its way nearer than the goal's
  // centre (goal_blocked_ahead).
  if (may_arrive &&
      ((d.stuck && near_goal_facing_it(d, 1.0 / 3.0)) ||
       (d.held && near_goal_facing_it(d, params_.held_goal_cells) && goal_blocked_ahead(d, scan))) &&
      rivals_clear(d)) {
    d.mode = ContinuousMode::kArrived;
    turning_away_ = 0;
    held_count_ = 0;
    return d;
  }
  if (turning_away_ > 0) {
    --turning_away_;
    d.mode = estimate_.confident ? ContinuousMode::kNavigating : ContinuousMode::kLocalizing;
    turn_away(scan, d);
    return d;
  }
  if (!estimate_.confident) {
    d.mode = ContinuousMode::kLocalizing;
    explore(scan, d);
    commanded_forward_ = d.linear_mps > 0.02;
    planned_ = false;
    return d;
  }
  if (may_arrive && chebyshev(d.cell, goal_) <= params_.goal_radius_cells) {
    planned_ = false;
    if (rivals_clear(d)) {
      d.mode = ContinuousMode::kArrived;
      return d;
    }
    d.mode = ContinuousMode::kLocalizing;
    explore(scan, d);
    commanded_forward_ = d.linear_mps > 0.02;
    return d;
  }
  if (!plan_from(d.cell, s)) {
    d.mode = ContinuousMode::kNoPath;
    explore(scan, d);
    commanded_forward_ = d.linear_mps > 0.02;
    planned_ = false;
    return d;
  }
  d.mode = ContinuousMode::kNavigating;
  planned_ = true;
  const TrackerOutput t = track_path(path_m_, d.pose, params_.tracker, 0.0, d.clearance_m);
  d.linear_mps = t.linear_mps;
  d.angular_radps = t.angular_radps;
  commanded_forward_ = d.linear_mps > 0.02;
  return d;
}

// Returns in the robot's way (ahead, within its radius either side) nearer than the goal cell's
// centre: what holds it is between it and the goal (a wall on the goal's far side is not).
bool ContinuousNavigator::goal_blocked_ahead(const ContinuousDecision& d, const Scan& scan) const {
  constexpr int kMinReturns = 3;
  const double s = d.scale_m_per_cell;
  const double to_centre_m = std::hypot((goal_.col + 0.5) * s - d.pose.x_m, -(goal_.row + 0.5) * s - d.pose.y_m);
  int in_the_way = 0;
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  for (std::size_t k = 0; k < n; ++k) {
    if (!valid_return(scan, k)) continue;
    const double forward = scan.ranges_m[k] * std::cos(scan.angles_rad[k]);
    const double left = scan.ranges_m[k] * std::sin(scan.angles_rad[k]);
    if (forward > 0.0 && forward < to_centre_m && std::abs(left) < params_.robot_radius_m) ++in_the_way;
  }
  return in_the_way >= kMinReturns;
}

bool ContinuousNavigator::near_goal_facing_it(const ContinuousDecision& d, double within_cells) const {
  const double s = d.scale_m_per_cell;
  const double x = d.pose.x_m / s, y = -d.pose.y_m / s;  // cells
  const double dx = std::max({goal_.col - x, 0.0, x - (goal_.col + 1.0)});
  const double dy = std::max({goal_.row - y, 0.0, y - (goal_.row + 1.0)});
  if (std::hypot(dx, dy) > within_cells) return false;
  const double bearing = std::atan2(-(goal_.row + 0.5 - y), goal_.col + 0.5 - x);
  return std::abs(wrap_angle_rad(bearing - d.pose.yaw_rad)) <= kPi / 3.0;
}

void ContinuousNavigator::turn_away(const Scan& scan, ContinuousDecision& d) const {
  double left = 0.0, right = 0.0;
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  for (std::size_t k = 0; k < n; ++k) {
    if (!valid_return(scan, k)) continue;
    const double a = wrap_angle_rad(scan.angles_rad[k]);
    if (std::abs(a) <= kPi / 2.0) (a > 0.0 ? left : right) += scan.ranges_m[k];
  }
  d.linear_mps = 0.0;
  d.angular_radps = left >= right ? params_.explore_angular_radps : -params_.explore_angular_radps;
}

// A* from the estimate's cell, or from the free neighbour nearest to it when the estimate sits in
// a wall cell (a sketch's walls are drawn where they roughly are), to the goal; then cell centres
// in metres at the current scale.
bool ContinuousNavigator::plan_from(CellIndex from, double scale) {
  CellIndex start = from;
  if (!map_.is_free(start)) {
    bool found = false;
    for (int dr = -1; dr <= 1 && !found; ++dr)
      for (int dc = -1; dc <= 1 && !found; ++dc) {
        const CellIndex c{from.row + dr, from.col + dc};
        if (map_.is_free(c)) {
          start = c;
          found = true;
        }
      }
    if (!found) return false;
  }
  if (!astar_.plan(start, goal_, path_cells_)) return false;
  path_m_.clear();
  for (const CellIndex& c : path_cells_) path_m_.push_back({(c.col + 0.5) * scale, -(c.row + 0.5) * scale});
  return true;
}

// Towards open space: steer at the longest return within a quarter turn either side, slower the
// more it turns; turn in place, to the more open side, when something is close ahead, and keep
// turning that way until the way ahead is clear (choosing the side afresh each step swung the
// robot back and forth between two blocked headings: wrs20_arena, cmn-sim --seed 91). Slowing
// down near things instead, and turning in place only where the obstacle stop would hold the
// robot, did no better (200 trials: aws_bookstore 99.5% against 100%, wrs20_arena 99% both).
void ContinuousNavigator::explore(const Scan& scan, ContinuousDecision& d) {
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  double left = 0.0, right = 0.0, best_range = -1.0, best_angle = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double a = wrap_angle_rad(scan.angles_rad[k]);
    if (!std::isfinite(a) || std::abs(a) > kPi / 2.0) continue;
    // Beyond the sensor's reach (+inf) is open as far as it sees; NaN, 0 and the like say nothing.
    const float raw = scan.ranges_m[k];
    const double r = valid_return(scan, k) ? raw : (std::isinf(raw) && raw > 0.0f ? scan.range_max_m : 0.0);
    (a > 0.0 ? left : right) += r;
    if (r > best_range) {
      best_range = r;
      best_angle = a;
    }
  }
  if (n == 0 || best_range <= 0.0) return;  // nothing seen: stand still
  if (d.clearance_m < params_.explore_clearance_m) {
    if (explore_turn_ == 0) explore_turn_ = left >= right ? 1 : -1;
    d.angular_radps = explore_turn_ * params_.explore_angular_radps;
    return;
  }
  explore_turn_ = 0;
  d.angular_radps = std::clamp(1.5 * best_angle, -params_.explore_angular_radps, params_.explore_angular_radps);
  d.linear_mps = params_.explore_linear_mps * std::pow(1.0 - std::abs(best_angle) / kPi, 2.0);
}

}  // namespace cmn
