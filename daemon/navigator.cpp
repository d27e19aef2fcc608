#include "daemon/navigator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "estimators/wall_direction.hpp"

namespace cmn {

namespace {

// PolicyParams::align_at_start: the largest first trim. Walls are found modulo 90 degrees, so 45
// is a tie between two headings.
constexpr double kStartAlignMaxRad = 44.0 * std::numbers::pi / 180.0;

InformationExplorerParams explorer_params(const NavigatorParams& p) {
  InformationExplorerParams e = p.explorer;
  e.patch_cells = p.filter.patch_cells;
  return e;
}

void validate(const NavigatorParams& p) {
  const PolicyParams& q = p.policy;
  if (!(q.explore_below_p >= 0.0 && q.explore_below_p <= 1.0))
    throw std::invalid_argument("policy explore_below_p must be in [0, 1]");
  if (!(q.arrive_above_p > 0.0 && q.arrive_above_p <= 1.0))
    throw std::invalid_argument("policy arrive_above_p must be in (0, 1]");
  if (!(q.wall_ahead_fraction > 0.0 && q.wall_ahead_fraction < 1.0))
    throw std::invalid_argument("policy wall_ahead_fraction must be in (0, 1)");
  if (q.max_consecutive_turns < 1) throw std::invalid_argument("policy max_consecutive_turns must be >= 1");
  if (q.confidence_radius_cells < 0 || q.confidence_radius_cells > 3)
    throw std::invalid_argument("policy confidence_radius_cells must be in 0..3");
  if (q.arrival_confirmations < 1) throw std::invalid_argument("policy arrival_confirmations must be >= 1");
  if (!(q.heading_trim_max_rad >= 0.0 && q.heading_trim_max_rad < 0.7854))
    throw std::invalid_argument("policy heading_trim_max_rad must be in [0, pi/4)");
  if (!(q.estimate_switch_ratio >= 1.0)) throw std::invalid_argument("policy estimate_switch_ratio must be >= 1");
  if (!(p.step_m > 0.0)) throw std::invalid_argument("step_m must be > 0");
  if (!(p.assumed_cell_m > 0.0)) throw std::invalid_argument("assumed_cell_m must be > 0");
  if (!(p.odometry_sigma_fraction >= 0.0 && p.odometry_sigma_fraction <= 1.0))
    throw std::invalid_argument("odometry_sigma_fraction must be in [0, 1]");
  if (!(p.measure_after_m >= 0.0)) throw std::invalid_argument("measure_after_m must be >= 0");
  if (!(p.uniform_mix >= 0.0 && p.uniform_mix < 1.0)) throw std::invalid_argument("uniform_mix must be in [0, 1)");
  if (!(p.collapse_mix >= 0.0 && p.collapse_mix < 1.0)) throw std::invalid_argument("collapse_mix must be in [0, 1)");
  if (!(p.collapse_log_ratio < 0.0) || !std::isfinite(p.collapse_log_ratio))
    throw std::invalid_argument("collapse_log_ratio must be finite and < 0");
  if (!(p.fit_drop_nats >= 0.0) || !std::isfinite(p.fit_drop_nats)) throw std::invalid_argument("fit_drop_nats must be >= 0");
  if (!(p.fit_alpha > 0.0 && p.fit_alpha <= 1.0)) throw std::invalid_argument("fit_alpha must be in (0, 1]");
  if (!(p.fit_drop_sigmas >= 0.0) || !std::isfinite(p.fit_drop_sigmas)) throw std::invalid_argument("fit_drop_sigmas must be >= 0");
  if (!(p.robot_radius_m > 0.0)) throw std::invalid_argument("robot_radius_m must be > 0");
  if (!(p.clearance_margin_m >= 0.0)) throw std::invalid_argument("clearance_margin_m must be >= 0");
  if (!(p.blocked_below_fraction >= 0.0 && p.blocked_below_fraction <= 1.0))
    throw std::invalid_argument("blocked_below_fraction must be in [0, 1]");
  if (p.blocked_memory_steps < 0) throw std::invalid_argument("blocked_memory_steps must be >= 0");
  if (const char* why = p.coverage.invalid_reason()) throw std::invalid_argument(std::string("coverage ") + why);
}

// Occupied fraction of the robot's left (top third of rows) or right (bottom third) side of the
// local grid, over the middle third of columns.
double side_occupied_fraction(const LocalOccupancy& g, bool left) {
  const int n = g.size_px();
  const int r0 = left ? 0 : 2 * n / 3, r1 = left ? n / 3 : n;
  int occ = 0, total = 0;
  for (int r = r0; r < r1; ++r)
    for (int c = n / 3; c < 2 * n / 3; ++c) {
      occ += g.at(r, c) < 0.5f ? 1 : 0;
      ++total;
    }
  return total ? static_cast<double>(occ) / total : 0.0;
}

Action turn_action(Turn t) { return t == Turn::kLeft ? Action::kTurnLeft : Action::kTurnRight; }

}  // namespace

NavigatorParams scaled_to_cell(NavigatorParams params, double cell_m) {
  if (!(cell_m > 0.0) || !std::isfinite(cell_m)) throw std::invalid_argument("scale hint: cell size must be > 0");
  params.grid.m_per_px = params.filter.patch_cells * cell_m / params.grid.size_px;
  params.step_m = cell_m;
  params.assumed_cell_m = cell_m;
  return params;
}

NavigatorParams with_unknown_scale(NavigatorParams params, double min_m, double max_m, double hint_m, bool per_axis) {
  if (!(min_m > 0.0 && max_m >= min_m) || !std::isfinite(max_m))
    throw std::invalid_argument("scale range: need 0 < min <= max metres per cell");
  if (!(hint_m >= 0.0) || !std::isfinite(hint_m)) throw std::invalid_argument("scale hint: cell size must be >= 0");
  const double start = hint_m > 0.0 ? std::clamp(hint_m, min_m, max_m) : std::sqrt(min_m * max_m);
  params = scaled_to_cell(params, start);
  params.scale.min_m_per_cell = min_m;
  params.scale.max_m_per_cell = max_m;
  params.scale.prior_m_per_cell = hint_m > 0.0 ? hint_m : ScaleBankParams::kUnsetScale;
  params.scale.per_axis = per_axis;
  return params;
}

namespace {

ScaleBankParams bank_params(const NavigatorParams& p) {
  ScaleBankParams b = p.scale;
  if (b.min_m_per_cell == ScaleBankParams::kUnsetScale && b.max_m_per_cell == ScaleBankParams::kUnsetScale) {
    b.min_m_per_cell = b.max_m_per_cell = p.assumed_cell_m;  // the scale is known
  }
  return b;
}

// How an observation becomes a grid, for the bank's scales and the wall-ahead test alike.
ObservationDrawParams draw_params(const NavigatorParams& p) { return {p.rays, p.depth_corner_fill, p.corners}; }

}  // namespace

const char* nav_mode_name(NavMode m) {
  switch (m) {
    case NavMode::kExploring: return "exploring";
    case NavMode::kPlanning: return "planning";
    case NavMode::kArrived: return "arrived";
    case NavMode::kUnreachable: return "unreachable";
  }
  return "?";
}

DiscreteNavigator::DiscreteNavigator(const CoarseMap& map, const NavigatorParams& params,
                                     CellIndex goal)
    : map_(map.with_unknown_as(UnknownPolicy::kAsOccupied)),
      params_((validate(params), params)),
      bank_(map_, params.filter, bank_params(params), params.grid, params.assumed_cell_m, draw_params(params)),
      forward_m_(params.step_m),
      plan_map_(map_),
      astar_(plan_map_),
      explorer_(map_, explorer_params(params)),
      grid_(params.grid),
      drawer_(draw_params(params)),
      goal_(goal) {
  if (params_.policy.symmetry_agreement > 0.0) twins_ = find_map_twins(map_, params_.policy.symmetry_agreement);
  set_goal(goal);
  path_.reserve(static_cast<std::size_t>(map_.rows() + map_.cols()) * 4);
}

void DiscreteNavigator::set_goal(CellIndex goal) {
  if (!map_.is_free(goal)) {
    throw std::invalid_argument("goal (" + std::to_string(goal.row) + ", " + std::to_string(goal.col) +
                                ") is not a free cell of the map");
  }
  goal_ = goal;
  belief_planner_stale_ = true;
}

ScaleEstimate DiscreteNavigator::scale_estimate() const { return bank_.estimate(); }

// The grid the policy looks at (wall ahead, open side) spans the patch at the current scale.
void DiscreteNavigator::rescale_grid(double cell_m) {
  const double m_per_px = params_.grid.m_per_px * cell_m / params_.assumed_cell_m;
  if (grid_.m_per_px() != m_per_px) grid_ = LocalOccupancy({params_.grid.size_px, m_per_px});
}

// The settled belief's scan fits worse than a random place would, or far worse than it has been
// fitting. Also keeps the running average of the fit (measurements that do not trigger).
bool DiscreteNavigator::lost_the_truth(const Decision& d) {
  if (!std::isfinite(d.log_evidence)) return false;
  const bool worse_than_uniform =
      std::isfinite(d.log_uniform_evidence) && d.log_evidence - d.log_uniform_evidence < params_.collapse_log_ratio;
  const double drop = std::max(params_.fit_drop_nats, params_.fit_drop_sigmas * std::sqrt(fit_variance_));
  const bool fell = params_.fit_drop_nats > 0.0 && fit_started_ && d.log_evidence < fit_average_ - drop;
  if (worse_than_uniform || fell) return true;
  if (fit_started_) {
    const double dev = d.log_evidence - fit_average_;
    fit_average_ += params_.fit_alpha * dev;
    fit_variance_ = (1.0 - params_.fit_alpha) * (fit_variance_ + params_.fit_alpha * dev * dev);
  } else {
    fit_average_ = d.log_evidence;
    fit_variance_ = 0.0;
  }
  fit_started_ = true;
  return false;
}

void DiscreteNavigator::relocalize() {
  bank_.reset();
  arrival_votes_ = 0;
  seeking_evidence_ = false;
  have_estimate_ = false;
  aligned_ = false;
  last_confidence_ = 0.0;
  fit_started_ = false;
  since_measure_m_ = 1e9;
}

// Success is being within one cell of the goal, so arrival is judged on the same area: CMN cannot
// tell neighbouring cells apart reliably (the robot may be anywhere inside a cell), but it can be
// sure it is next to the goal.
double DiscreteNavigator::goal_area_mass() const { return area_mass(goal_); }

double DiscreteNavigator::area_mass(CellIndex centre) const {
  double m = 0.0;
  for (int dr = -1; dr <= 1; ++dr)
    for (int dc = -1; dc <= 1; ++dc) {
      const CellIndex c{centre.row + dr, centre.col + dc};
      if (map_.in_bounds(c)) m += filter().mass_of(c);
    }
  return m;
}

// The goal has an image elsewhere under a map symmetry, and the belief is confident at the goal
// or at that image: the robot is at one of two places it cannot tell apart.
bool DiscreteNavigator::goal_has_twin(bool confident_at_goal) const {
  for (const MapTwin& t : twins_) {
    const CellIndex g = t.apply(goal_);
    if (std::max(std::abs(g.row - goal_.row), std::abs(g.col - goal_.col)) <= 1) continue;
    if (confident_at_goal || area_mass(g) >= params_.policy.arrive_above_p) return true;
  }
  return false;
}

bool DiscreteNavigator::belief_has_rival(const Hypothesis& best) const {
  std::array<Hypothesis, 64> top;
  const std::size_t n = filter().top_k(top);
  const auto cluster = [this](CellIndex at) {
    double m = 0.0;
    for (int dr = -2; dr <= 2; ++dr)
      for (int dc = -2; dc <= 2; ++dc) m += filter().mass_of({at.row + dr, at.col + dc});
    return m;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const CellIndex c = top[i].cell;
    if (std::max(std::abs(c.row - best.cell.row), std::abs(c.col - best.cell.col)) < 3) continue;
    const double mine = cluster(best.cell), rival = cluster(c);
    return rival >= params_.policy.rival_ratio * mine && mine + rival >= 0.5;
  }
  return false;
}

bool DiscreteNavigator::blocked_facing_goal(const Hypothesis& est, bool wall) const {
  return (wall || last_forward_blocked_) && cmn::step(est.cell, est.heading) == goal_;
}

int DiscreteNavigator::layer_of(Heading h) const {
  for (int l = 0; l < filter().layers(); ++l)
    if (filter().layer_heading(l) == h) return l;
  return 0;  // a known-heading filter has one layer
}

double DiscreteNavigator::estimate_mass(const Hypothesis& est) const {
  const int radius = params_.policy.confidence_radius_cells;
  if (radius == 0) return filter().mass_of(est.cell);
  const auto b = filter().belief(layer_of(est.heading));
  double m = 0.0;
  for (int dr = -radius; dr <= radius; ++dr)
    for (int dc = -radius; dc <= radius; ++dc) {
      const CellIndex c{est.cell.row + dr, est.cell.col + dc};
      if (map_.in_bounds(c)) m += b[map_.index(c)];
    }
  return m;
}

Hypothesis DiscreteNavigator::update_estimate() {
  const Hypothesis best = filter().best();
  if (have_estimate_) {
    estimate_.p = filter().belief(layer_of(estimate_.heading))[map_.index(estimate_.cell)];
    if (estimate_.p * params_.policy.estimate_switch_ratio >= best.p) return estimate_;
  }
  estimate_ = best;
  have_estimate_ = true;
  return estimate_;
}

Action DiscreteNavigator::turn_toward_open_side() {
  const double left = side_occupied_fraction(grid_, true);
  const double right = side_occupied_fraction(grid_, false);
  Turn t;
  if (std::abs(left - right) > 0.05) t = left < right ? Turn::kLeft : Turn::kRight;
  else t = last_turn_;  // keep turning the same way: the side just seen is not looked at again
  return turn_action(t);
}

bool DiscreteNavigator::forward_clear(const Scan& scan) const {
  const double half_width = params_.robot_radius_m + params_.clearance_margin_m;
  const double reach = forward_m_ + params_.robot_radius_m;
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  if (!forward_coverage(scan.angles_rad.data(), scan.ranges_m.data(), n, scan.range_min_m, scan.range_max_m,
                        params_.coverage)
           .sufficient)
    return false;  // blind ahead is not clear ahead
  for (std::size_t i = 0; i < n; ++i) {
    const float r = scan.ranges_m[i];
    if (!is_valid_return(r, scan.range_min_m, scan.range_max_m)) continue;
    const double x = r * std::cos(scan.angles_rad[i]), y = r * std::sin(scan.angles_rad[i]);
    if (x > 0.0 && x < reach && std::abs(y) < half_width) return false;
  }
  return true;
}

void DiscreteNavigator::remember_blocked(CellIndex c) {
  if (!map_.is_free(c) || c == goal_ || params_.blocked_memory_steps == 0) return;
  plan_map_.set(c, Cell::kOccupied);
  blocked_.push_back({c, params_.blocked_memory_steps});
  astar_ = AStar(plan_map_);
  belief_planner_stale_ = true;
}

void DiscreteNavigator::age_blocked() {
  bool changed = false;
  for (auto& b : blocked_) changed |= --b.steps_left == 0;
  if (!changed) return;
  std::erase_if(blocked_, [](const Blocked& b) { return b.steps_left <= 0; });
  plan_map_ = map_;
  for (const auto& b : blocked_) plan_map_.set(b.cell, Cell::kOccupied);
  astar_ = AStar(plan_map_);
  belief_planner_stale_ = true;
}

Action DiscreteNavigator::explore_action(bool wall) {
  if (wall || last_forward_blocked_) return turn_toward_open_side();
  return Action::kForward;
}

Action DiscreteNavigator::informative_action(bool wall) {
  const std::optional<ExplorationChoice> c = explorer_.choose(filter(), !wall && !last_forward_blocked_);
  return c ? c->action : explore_action(wall);
}

BeliefActionValues DiscreteNavigator::belief_action_values() {
  if (belief_planner_stale_) {
    belief_planner_.set_goal(plan_map_, goal_);
    belief_planner_stale_ = false;
  }
  return belief_planner_.evaluate(filter());
}

Action DiscreteNavigator::belief_plan_action(const Hypothesis& est, bool wall) {
  const Action a = BeliefActionPlanner::choose(belief_action_values(), true, last_turn_);
  if (a != Action::kForward || (!wall && !last_forward_blocked_)) return a;
  // The way the belief says to go is blocked in the world: plan around the estimate's cell ahead
  // for a while (as in plan_action) and take the better turn.
  remember_blocked(cmn::step(est.cell, est.heading));
  return BeliefActionPlanner::choose(belief_action_values(), false, last_turn_);
}

Action DiscreteNavigator::plan_action(const Hypothesis& est, bool wall, NavMode& mode) {
  if (!astar_.plan(est.cell, goal_, path_)) {
    mode = NavMode::kUnreachable;
    return explore_action(wall);
  }
  mode = NavMode::kPlanning;
  if (path_.size() < 2) return explore_action(wall);  // on the goal, not yet sure of it
  if (params_.policy.belief_planning) return belief_plan_action(est, wall);
  const Action a = action_toward(est.heading, path_[0], path_[1]);
  if (a == Action::kForward && (wall || last_forward_blocked_)) {
    // The map says the way is free and the scan says it is not: plan around it for a while,
    // or the planner would point straight back at it after the turn.
    remember_blocked(path_[1]);
    return turn_toward_open_side();
  }
  return a;
}

// Turning in place gains nothing (a scan from the same spot says nothing new): after a few turns
// in a row, drive on if the way is clear, else keep turning the same way until it is. Turning
// back and forth between two blocked headings (symmetric hypotheses, or a goal behind an obstacle
// the map does not show) would go on forever.
Action DiscreteNavigator::break_turn_loop(Action a, bool wall) const {
  if (a == Action::kForward || consecutive_turns_ < params_.policy.max_consecutive_turns) return a;
  if (!wall && !last_forward_blocked_) return Action::kForward;
  return turn_action(last_turn_);
}

Decision DiscreteNavigator::step(const Scan& scan) { return step(scan, Observation{&scan, {}}); }

Decision DiscreteNavigator::step(const Scan& scan, const Observation& measurement) {
  Decision d;
  // The scale the policy works at: the estimate's along its heading (the last estimate's before
  // this measurement; the first time, the bank's prior).
  d.scale = bank_.estimate();
  const double cell_m = d.scale.along(have_estimate_ ? estimate_.heading : Heading::kEast);
  rescale_grid(cell_m);
  // A known scale drives exactly step_m (no rounding through the estimate).
  forward_m_ = bank_.layers() == 1 ? params_.step_m : cell_m * params_.step_m / params_.assumed_cell_m;
  drawer_.draw(measurement, 1.0, grid_);  // throws on a bad view before the belief changed
  d.wall_ahead = wall_ahead(grid_, params_.policy.wall_ahead_fraction, params_.filter.patch_cells) ||
                 !forward_clear(scan);
  age_blocked();
  if (params_.policy.heading_trim_max_rad > 0.0) {
    const std::optional<double> wall = dominant_wall_direction_rad(scan);
    const double limit = params_.policy.align_at_start && !aligned_ ? kStartAlignMaxRad : params_.policy.heading_trim_max_rad;
    if (wall && std::abs(*wall) <= limit) {
      d.heading_trim_rad = *wall;
      aligned_ = true;
    }
  }
  if (since_measure_m_ >= params_.measure_after_m) {
    bank_.measure(measurement);
    since_measure_m_ = 0.0;
    d.measured = true;
    d.log_evidence = bank_.last_log_evidence();
    d.log_uniform_evidence = bank_.last_log_uniform_evidence();
    // Only a belief that had settled can have lost the truth: while it is still broad (the
    // scale's search, or the first steps) the evidence sits near the uniform one by construction.
    const bool settled = last_confidence_ >= params_.policy.explore_below_p;
    if (params_.collapse_mix > 0.0 && settled && lost_the_truth(d)) {
      bank_.mix_uniform(params_.collapse_mix);
      d.recovering = true;
      arrival_votes_ = 0;
    }
    if (!settled) fit_started_ = false;
    if (params_.uniform_mix > 0.0) bank_.mix_uniform(params_.uniform_mix);
    d.scale = bank_.estimate();
  }
  d.forward_m = forward_m_;
  d.estimate = update_estimate();
  d.confidence = estimate_mass(d.estimate);
  last_confidence_ = d.confidence;
  path_.clear();
  // The estimate itself must be the goal: tracking is often one cell off, and the goal area's
  // mass then still vouches for the robot being within one cell of the goal.
  const PolicyParams& policy = params_.policy;
  const bool placed = d.estimate.cell == goal_ || !policy.arrival_needs_estimate_on_goal ||
                      (policy.arrive_when_goal_blocked && blocked_facing_goal(d.estimate, d.wall_ahead));
  const bool confident_at_goal = placed && goal_area_mass() >= policy.arrive_above_p;
  d.symmetric_goal = goal_has_twin(confident_at_goal);
  d.ambiguous = d.symmetric_goal || belief_has_rival(filter().best());
  const bool at_goal = confident_at_goal && !d.symmetric_goal;  // never at a goal it cannot tell from its twin
  // A vote is a measurement from a distinct spot; the first one may be the last measurement,
  // taken here before a turn brought the robot to face the goal.
  if (!at_goal) arrival_votes_ = 0;
  else if (d.measured || arrival_votes_ == 0) ++arrival_votes_;
  if (at_goal && arrival_votes_ >= policy.arrival_confirmations) {
    d.mode = NavMode::kArrived;
    return d;
  }
  if (at_goal) {
    // Confirm from another spot: one step on (or a turn, then a step), then measure again.
    d.mode = NavMode::kPlanning;
    d.action = explore_action(d.wall_ahead);
    return d;
  }
  if (policy.seek_evidence_at_goal && d.estimate.cell == goal_) seeking_evidence_ = true;
  if (seeking_evidence_) {
    d.mode = NavMode::kExploring;
    d.action = explore_action(d.wall_ahead);
    if (d.action != Action::kForward) seeking_evidence_ = false;  // at a wall: plan back from here
  } else if (d.confidence < policy.explore_below_p) {
    d.mode = NavMode::kExploring;
    d.action = params_.seek_information ? informative_action(d.wall_ahead) : explore_action(d.wall_ahead);
  } else {
    d.action = plan_action(d.estimate, d.wall_ahead, d.mode);
  }
  d.action = break_turn_loop(d.action, d.wall_ahead);
  return d;
}

void DiscreteNavigator::executed(Action action, double travelled_m, bool blocked) {
  if (action == Action::kForward) {
    const double travelled = std::max(0.0, travelled_m);
    const double cell_m = have_estimate_ && bank_.layers() > 1 ? bank_.estimate().along(estimate_.heading)
                                                               : params_.assumed_cell_m;
    bank_.predict_travel(travelled, params_.odometry_sigma_fraction);
    const double p_move = std::min(travelled / cell_m, 1.0);
    since_measure_m_ += std::max(0.0, travelled_m);
    consecutive_turns_ = 0;
    last_forward_blocked_ = blocked;
    if (blocked && travelled_m < params_.blocked_below_fraction * forward_m_ && have_estimate_)
      remember_blocked(cmn::step(estimate_.cell, estimate_.heading));
    if (have_estimate_ && p_move >= 0.5) {
      const CellIndex ahead = cmn::step(estimate_.cell, estimate_.heading);
      if (map_.is_free(ahead)) estimate_.cell = ahead;
    }
    return;
  }
  const Turn t = action == Action::kTurnLeft ? Turn::kLeft : Turn::kRight;
  bank_.predict_turn(t);
  last_turn_ = t;
  ++consecutive_turns_;
  last_forward_blocked_ = false;
  if (have_estimate_)
    estimate_.heading = t == Turn::kLeft ? turned_left(estimate_.heading) : turned_right(estimate_.heading);
}

}  // namespace cmn
