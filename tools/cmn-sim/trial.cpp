#include "tools/cmn-sim/trial.hpp"

#include <algorithm>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <tuple>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "daemon/action_executor.hpp"
#include "daemon/planning/astar.hpp"
#include "daemon/runtime/worker_pool.hpp"
#include "estimators/wall_direction.hpp"

namespace cmn::sim {

namespace {

constexpr int kMinStartGoalCells = 3;
constexpr int kMaxDrawAttempts = 10000;

struct StartGoal {
  Pose2 start;
  CellIndex start_cell, goal;
  int shortest = 0;
  int region = 0;  // the world region both lie in (Scenario::room_point_region)
};

StartGoal draw_start_goal(const Scenario& sc, std::mt19937_64& rng) {
  std::uniform_int_distribution<std::size_t> pick(0, sc.room_points.size() - 1);
  std::uniform_real_distribution<double> yaw(-std::numbers::pi, std::numbers::pi);
  for (int attempt = 0; attempt < kMaxDrawAttempts; ++attempt) {
    const std::size_t s = pick(rng);
    const int region = sc.room_point_region[s];
    CellIndex goal;
    if (sc.fixed_goal) {
      goal = *sc.fixed_goal;
      if (std::find(sc.fixed_goal_regions.begin(), sc.fixed_goal_regions.end(), region) ==
          sc.fixed_goal_regions.end())
        continue;
    } else {
      const std::size_t g = pick(rng);
      if (sc.room_point_region[g] != region) continue;
      goal = sc.room_point_cells[g];
    }
    const CellIndex start_cell = sc.room_point_cells[s];
    const int cs = sc.component[sc.coarse.index(start_cell)];
    if (cs < 0 || cs != sc.component[sc.coarse.index(goal)]) continue;
    const int d = bfs_distances(sc.coarse, start_cell)[sc.coarse.index(goal)];
    if (d < kMinStartGoalCells) continue;
    const Eigen::Vector2d& p = sc.room_points[s];
    return {Pose2(p.x(), p.y(), yaw(rng)), start_cell, goal, d, region};
  }
  throw std::runtime_error("could not draw a reachable start and goal");
}

// Scenario::kidnap_at_step: somewhere else in the same world region (the goal stays reachable),
// at least kMinStartGoalCells from where it was, turned by a random multiple of 90 degrees (put
// down along the walls, as it was, but facing any of the four ways).
Pose2 draw_kidnap_pose(const Scenario& sc, const StartGoal& sg, const Pose2& now, std::mt19937_64& rng) {
  std::uniform_int_distribution<std::size_t> pick(0, sc.room_points.size() - 1);
  std::uniform_int_distribution<int> quarter(0, 3);
  const CellIndex here = sc.reg.cell_of(now.position_m);
  for (int attempt = 0; attempt < kMaxDrawAttempts; ++attempt) {
    const std::size_t s = pick(rng);
    if (sc.room_point_region[s] != sg.region || chebyshev(sc.room_point_cells[s], here) < kMinStartGoalCells) continue;
    const Eigen::Vector2d& p = sc.room_points[s];
    return Pose2(p.x(), p.y(), wrap_angle_rad(now.yaw_rad + quarter(rng) * std::numbers::pi / 2));
  }
  return now;  // a region too small to be carried away in: not kidnapped
}

bool localized_at(const Scenario& sc, const Decision& d, const Pose2& truth) {
  const CellIndex cell = sc.reg.cell_of(truth.position_m);
  return chebyshev(cell, d.estimate.cell) <= 1 && sc.reg.heading_of(truth.yaw_rad) == d.estimate.heading;
}

// What carrying out one decision did: the true distance, what odometry told the navigator, and
// whether the way was blocked.
struct Executed {
  bool report = true;  // tell the navigator (a turn that did not complete is not told)
  double true_m = 0.0;
  double odometry_m = 0.0;
  bool blocked = false;
  bool collided = false;
  int timeouts = 0;
};

// Discrete mode. The robot's controller pivots to absolute cardinal yaws in its odometry frame,
// so pivot errors do not add up; only odometry's own drift does.
class DiscreteExecutor {
 public:
  DiscreteExecutor(const Scenario& sc, WorldSim& sim, std::mt19937_64& rng) : sc_(sc), sim_(sim), rng_(rng) {}

  void align_with_walls(Scan& scan) {
    sim_.scan(scan);
    const std::optional<double> wall = dominant_wall_direction_rad(scan, WallDirectionParams{});
    if (wall) sim_.pivot(*wall);  // the wall's direction becomes the robot's forward, one of four
    target_yaw_rad_ = sim_.pose().yaw_rad;  // odometry frame reset: this is "east"
  }

  // `camera_returns` (the depth camera's, or null) has no use here: WorldSim's forward stops at a
  // collision, there is no obstacle stop to feed.
  Executed execute(const Decision& d, const Scan&, const Scan* /*camera_returns*/) {
    const MoveResult m = move(d);
    // The robot knows how far it went from its odometry, which has its own error.
    const double odometry_m =
        m.distance_m * (1.0 + std::normal_distribution<double>(0.0, sc_.odom_distance_sigma_fraction)(rng_));
    return {true, m.distance_m, odometry_m, m.collided, m.collided, 0};
  }

  void finish(TrialResult&) const {}

  // ActionExecutor::panorama's views, the pivots done by the simulator: capture(k, yaw) with yaw
  // what odometry says the robot turned since view 0; then back onto the heading keeper.
  template <class Capture>
  int panorama(const Scan&, Capture&& capture) {
    const double start = sim_.pose().yaw_rad + odom_error_rad_;
    capture(0, 0.0);
    for (int k = 1; k <= 4; ++k) {
      odom_error_rad_ += std::normal_distribution<double>(0.0, sc_.odom_yaw_drift_sigma_rad)(rng_);
      const double believed_yaw = sim_.pose().yaw_rad + odom_error_rad_;
      sim_.pivot(wrap_angle_rad(target_yaw_rad_ + (k % 4) * std::numbers::pi / 2 - believed_yaw));
      if (k < 4) capture(k, wrap_angle_rad(sim_.pose().yaw_rad + odom_error_rad_ - start));
    }
    return 4;
  }

  // The robot was carried off and turned by this much: its odometry did not see it.
  void kidnapped(double turned_rad) { odom_error_rad_ -= turned_rad; }

 private:
  MoveResult move(const Decision& d) {
    const Action a = d.action;
    if (d.heading_trim_rad != 0.0) {
      // The walls say where the cardinal frame is: from here on the odometry yaw at which the
      // robot lines up with them is the target, and the robot turns onto it now.
      target_yaw_rad_ = sim_.pose().yaw_rad + odom_error_rad_ + d.heading_trim_rad;
      sim_.pivot(d.heading_trim_rad);
    }
    if (a == Action::kForward) return sim_.forward(d.forward_m > 0.0 ? d.forward_m : sc_.nav.step_m);
    target_yaw_rad_ += a == Action::kTurnLeft ? std::numbers::pi / 2 : -std::numbers::pi / 2;
    odom_error_rad_ += std::normal_distribution<double>(0.0, sc_.odom_yaw_drift_sigma_rad)(rng_);
    const double believed_yaw = sim_.pose().yaw_rad + odom_error_rad_;
    sim_.pivot(wrap_angle_rad(target_yaw_rad_ - believed_yaw));
    return {};
  }

  const Scenario& sc_;
  WorldSim& sim_;
  std::mt19937_64& rng_;
  double target_yaw_rad_ = 0.0;  // the heading keeper, in the (simulated) odometry frame
  double odom_error_rad_ = 0.0;
};

// Physics mode: the decision goes through the daemon's own ActionExecutor (the same heading
// keeper, trim, turn and block rules as cmnd's worker), whose commands the real control law runs
// in lockstep (LockstepRobot). One difference is the simulator's, not the executor's: a bumper
// latch is cleared once the bumper is released (LockstepRobot::run), as nobody is there to send
// `resume`.
class PhysicsExecutor final : private CommandChannel {
 public:
  PhysicsExecutor(const Scenario& sc, WorldSim& sim)
      : robot_(sim, sc.lockstep), sim_(sim),
        executor_(sc.lockstep.control.controllers.pivot_tolerance_rad, sc.nav.step_m) {}

  void align_with_walls(Scan& scan) {
    sim_.scan(scan);
    robot_.use_scan(scan);
    timeouts_ += executor_.align_with_walls(scan, *this).timeouts;
  }

  // `scan` is the navigator's measurement of this step, taken at rest just now; `camera_returns`
  // the depth camera's forward view as returns (issue 13), which the obstacle stop sees too.
  Executed execute(const Decision& d, const Scan& scan, const Scan* camera_returns) {
    robot_.remember_returns(camera_returns ? *camera_returns : Scan{});
    robot_.use_scan(scan);
    const double distance_before = robot_.true_distance_m();
    collided_ = false;
    const ExecutedAction a = executor_.execute(d, *this);
    Executed e;
    e.report = a.tell_navigator;
    e.odometry_m = a.odometry_m;
    e.blocked = a.blocked;
    e.collided = collided_;
    e.timeouts = a.timeouts;
    e.true_m = robot_.true_distance_m() - distance_before;
    return e;
  }

  template <class Capture>
  int panorama(const Scan& scan, Capture&& capture) {
    robot_.use_scan(scan);
    int views = 0;
    timeouts_ += executor_.panorama(*this, capture, views).timeouts;
    return views;
  }

  // Nothing to do: the wheel odometry integrates the wheels, which did not turn while the
  // simulator moved the robot.
  void kidnapped(double) {}

  void finish(TrialResult& r) const {
    r.sim_seconds = robot_.sim_seconds();
    r.control_ticks = robot_.ticks();
    r.timeouts += timeouts_;
  }

 private:
  MotionOutcome run(const rt::Command& cmd, const char*) override {
    const CommandOutcome o = robot_.run(cmd);
    collided_ = collided_ || o.collided;
    return {o.kind, o.flags, o.travelled_m};
  }
  double odometry_yaw_rad() override { return robot_.odometry_pose().yaw_rad; }

  LockstepRobot robot_;
  WorldSim& sim_;
  ActionExecutor executor_;
  bool collided_ = false;  // the bumper pressed during this action
  int timeouts_ = 0;       // of the alignment
};

// The trial's depth camera (Scenario::perception depth or fused): frames rendered in the simulated
// world, reduced to rays, placed as a panorama's views.
class DepthRig {
 public:
  DepthRig(const Scenario& sc, const WorldSim& sim, std::uint64_t seed)
      : sc_(sc), sim_(sim), camera_(sim, sc.camera, seed ^ 0xd435),
        occupancy_(sc.depth, camera_.out_width_px(), camera_.out_height_px()) {}

  // View k, seen from where the robot truly is now, placed at `yaw_rad` (what odometry says).
  void capture(int k, double yaw_rad) {
    const auto i = static_cast<std::size_t>(k);
    occupancy_.extract(camera_.render(sim_.pose(), z16_), rays_[i]);
    views_[i] = {&rays_[i], yaw_rad};
  }
  // The obstacles of the views taken this step as returns from the robot's centre: the obstacle
  // stop's share of the camera.
  const Scan& returns() const { return returns_; }
  void set_returns(int views) {
    returns_.angles_rad.clear();
    returns_.ranges_m.clear();
    returns_.range_min_m = std::numeric_limits<float>::max();
    returns_.range_max_m = 0.0f;
    for (int k = 0; k < views; ++k) append_depth_obstacles(views_[static_cast<std::size_t>(k)], returns_);
  }
  // The measurement of the first `views` views, with the LiDAR's scan when fused.
  Observation observation(int views, const Scan& scan) const {
    return {sc_.perception == Perception::kFused ? &scan : nullptr,
            std::span<const PlacedDepthView>(views_.data(), static_cast<std::size_t>(views))};
  }

 private:
  const Scenario& sc_;
  const WorldSim& sim_;
  SimDepthCamera camera_;
  DepthOccupancy occupancy_;
  std::vector<std::uint8_t> z16_;
  std::array<DepthRays, 4> rays_;
  std::array<PlacedDepthView, 4> views_{};
  Scan returns_;
};

TrialFrame frame_of(int step, const WorldSim& sim, const Scenario& sc, const Decision& d,
                    const DiscreteNavigator& nav) {
  TrialFrame f;
  f.step = step;
  f.true_pose = sim.pose();
  f.true_cell = sc.reg.cell_of(sim.pose().position_m);
  f.decision = d;
  f.path = nav.path();
  for (int l = 0; l < nav.filter().layers(); ++l) {
    const auto b = nav.filter().belief(l);
    f.belief.emplace_back(b.begin(), b.end());
    f.layer_headings.push_back(nav.filter().layer_heading(l));
  }
  return f;
}

}  // namespace

namespace {

// 4-connected regions of the pixels where the robot fits; -1 elsewhere.
std::vector<int> fitting_regions(const WorldMap& world, const WorldSim& probe) {
  const std::size_t w = static_cast<std::size_t>(world.width), h = static_cast<std::size_t>(world.height);
  std::vector<int> region(w * h, -2);  // -2: not yet looked at
  for (std::size_t r = 0; r < h; ++r)
    for (std::size_t c = 0; c < w; ++c) {
      const Eigen::Vector2d xy = world.world_of({static_cast<double>(c) + 0.5, static_cast<double>(r) + 0.5});
      region[r * w + c] = probe.fits(xy.x(), xy.y()) ? -2 : -1;
    }
  int next = 0;
  std::vector<std::size_t> stack;
  for (std::size_t i = 0; i < region.size(); ++i) {
    if (region[i] != -2) continue;
    region[i] = next;
    stack.push_back(i);
    while (!stack.empty()) {
      const std::size_t p = stack.back();
      stack.pop_back();
      const std::size_t pr = p / w, pc = p % w;
      const auto visit = [&](std::size_t q) {
        if (region[q] == -2) {
          region[q] = next;
          stack.push_back(q);
        }
      };
      if (pr > 0) visit(p - w);
      if (pr + 1 < h) visit(p + w);
      if (pc > 0) visit(p - 1);
      if (pc + 1 < w) visit(p + 1);
    }
    ++next;
  }
  return region;
}

}  // namespace

bool prepare_scenario(Scenario& sc) {
  const WorldSim probe(sc.world, sc.sim, 0);
  const std::vector<int> region = fitting_regions(sc.world, probe);
  sc.cell_has_room.assign(sc.coarse.cells().size(), 0);
  sc.room_points.clear();
  sc.room_point_cells.clear();
  sc.room_point_region.clear();
  sc.fixed_goal_regions.clear();
  for (int r = 0; r < sc.world.height; ++r)
    for (int c = 0; c < sc.world.width; ++c) {
      const int reg = region[static_cast<std::size_t>(r) * static_cast<std::size_t>(sc.world.width) + static_cast<std::size_t>(c)];
      if (reg < 0) continue;
      const Eigen::Vector2d xy = sc.world.world_of({c + 0.5, r + 0.5});
      const CellIndex cell = sc.reg.cell_of(xy);
      if (!sc.coarse.is_free(cell)) continue;
      sc.cell_has_room[sc.coarse.index(cell)] = 1;
      sc.room_points.push_back(xy);
      sc.room_point_cells.push_back(cell);
      sc.room_point_region.push_back(reg);
      if (sc.fixed_goal && cell == *sc.fixed_goal &&
          std::find(sc.fixed_goal_regions.begin(), sc.fixed_goal_regions.end(), reg) == sc.fixed_goal_regions.end())
        sc.fixed_goal_regions.push_back(reg);
    }
  const FreeComponents fc = free_components(sc.coarse);
  sc.component = fc.label;
  // A pair can be drawn when one world region with room spans enough cells of one coarse
  // component.
  std::set<std::tuple<int, int, std::size_t>> region_cells;  // (region, component, cell)
  std::map<std::pair<int, int>, int> cells_of;
  for (std::size_t p = 0; p < sc.room_points.size(); ++p) {
    const std::size_t cell = sc.coarse.index(sc.room_point_cells[p]);
    const int component = fc.label[cell];
    if (component >= 0 && region_cells.insert({sc.room_point_region[p], component, cell}).second)
      ++cells_of[{sc.room_point_region[p], component}];
  }
  return std::any_of(cells_of.begin(), cells_of.end(),
                     [](const auto& kv) { return kv.second >= kMinStartGoalCells + 1; });
}

namespace {

template <class Executor>
void navigate(const Scenario& sc, const StartGoal& sg, WorldSim& sim, Executor& exec, TrialResult& res,
              std::mt19937_64& rng, std::vector<TrialFrame>* frames) {
  DiscreteNavigator nav(sc.coarse, sc.nav, sg.goal);
  Scan scan;
  exec.align_with_walls(scan);
  std::optional<DepthRig> rig;
  if (sc.perception != Perception::kLidar) rig.emplace(sc, sim, res.seed);

  Decision d;
  int converged_since = -1;
  for (int step = 0;; ++step) {
    if (step == sc.kidnap_at_step && step > 0) {
      const Pose2 was = sim.pose();
      const Pose2 to = draw_kidnap_pose(sc, sg, was, rng);
      sim.set_pose(to);
      exec.kidnapped(wrap_angle_rad(to.yaw_rad - was.yaw_rad));
      if (to.position_m != was.position_m) res.kidnapped_at_step = step;
      converged_since = -1;
    }
    sim.scan(scan);  // the robot at rest: the last command has ended and the wheels settled
    if (rig) {
      // A measurement is a panorama; otherwise the camera's forward view tells what is ahead.
      int views = 1;
      if (nav.wants_measurement()) {
        views = exec.panorama(scan, [&](int k, double yaw_rad) { rig->capture(k, yaw_rad); });
        ++res.panoramas;
      } else {
        rig->capture(0, 0.0);
      }
      rig->set_returns(views);
      d = nav.step(scan, rig->observation(views, scan));
    } else {
      d = nav.step(scan);
    }
    const bool loc = localized_at(sc, d, sim.pose());
    res.steps_off_map += sc.coarse.is_free(sc.reg.cell_of(sim.pose().position_m)) ? 0 : 1;
    converged_since = loc ? (converged_since < 0 ? step : converged_since) : -1;
    // After a kidnapping: back within one cell and on the right cardinal heading.
    if (res.kidnapped_at_step && !res.recovered_after_steps && loc) res.recovered_after_steps = step - *res.kidnapped_at_step;
    if (frames) frames->push_back(frame_of(step, sim, sc, d, nav));
    if (d.mode == NavMode::kArrived) {
      res.declared_arrival = true;
      break;
    }
    if (step >= res.budget) break;
    const Executed e = exec.execute(d, scan, rig ? &rig->returns() : nullptr);
    res.forward_actions += d.action == Action::kForward ? 1 : 0;
    if (e.report) nav.executed(d.action, e.odometry_m, e.blocked);
    res.distance_m += e.true_m;
    res.collisions += e.collided ? 1 : 0;
    res.timeouts += e.timeouts;
    res.steps = step + 1;
  }
  exec.finish(res);
  res.localized = localized_at(sc, d, sim.pose());
  res.ambiguous = !res.declared_arrival && d.ambiguous;
  if (res.localized) res.steps_to_converge = converged_since;
  res.final_estimate = d.estimate.cell;
  const ScaleEstimate scale = nav.scale_estimate();
  res.scale_estimate_m_per_cell = {scale.x_m_per_cell, scale.y_m_per_cell};
  res.scale_truth_m_per_cell = sc.scale_truth_m_per_cell;
  res.scale_estimated = sc.scale_estimated;
}

// The truth in the continuous navigator's frame: (col, row) on the coarse map and the yaw there
// (the affine's linear part applied to the heading; north = -row is yaw pi/2).
struct MapPose {
  double x_cells, y_cells, yaw_rad;
};
MapPose map_pose_of(const Registration& reg, const Pose2& world) {
  const Eigen::Vector2d c = reg.cell_coords(world.position_m);
  const Eigen::Vector2d h = reg.affine.block<2, 2>(0, 0) * Eigen::Vector2d(std::cos(world.yaw_rad), std::sin(world.yaw_rad));
  return {c.x(), c.y(), std::atan2(-h.y(), h.x())};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Scenario::goals: the next goal, a room point of the trial's world region at least
// kMinStartGoalCells from `from` on the coarse map, and its distance; none after many tries.
std::optional<std::pair<CellIndex, int>> draw_next_goal(const Scenario& sc, const StartGoal& sg, CellIndex from,
                                                        std::mt19937_64& rng) {
  if (!sc.coarse.is_free(from)) return std::nullopt;
  const std::vector<int> dist = bfs_distances(sc.coarse, from);
  std::uniform_int_distribution<std::size_t> pick(0, sc.room_points.size() - 1);
  for (int attempt = 0; attempt < kMaxDrawAttempts; ++attempt) {
    const std::size_t g = pick(rng);
    if (sc.room_point_region[g] != sg.region) continue;
    const int d = dist[sc.coarse.index(sc.room_point_cells[g])];
    if (d >= kMinStartGoalCells) return std::pair{sc.room_point_cells[g], d};
  }
  return std::nullopt;
}

// Continuous CMN in physics mode: every continuous_period_s the navigator gets the odometry and
// the LiDAR's latest scan and answers a twist, which the real control law runs (LockstepRobot::
// drive_for) with a deadline of two periods. A step is one such iteration.
// What --render draws of a continuous step: the estimate (its heading rounded to the nearest
// cardinal), the path, and the particles' mass per cell as the one belief layer.
TrialFrame continuous_frame(int step, const WorldSim& sim, const Scenario& sc, const ContinuousDecision& d,
                            const ContinuousNavigator& nav, const Scan& scan) {
  TrialFrame f;
  f.step = step;
  f.true_pose = sim.pose();
  f.true_cell = sc.reg.cell_of(sim.pose().position_m);
  f.decision.mode = d.mode == ContinuousMode::kArrived      ? NavMode::kArrived
                    : d.mode == ContinuousMode::kNavigating ? NavMode::kPlanning
                    : d.mode == ContinuousMode::kNoPath     ? NavMode::kUnreachable
                                                            : NavMode::kExploring;
  const int quarter = static_cast<int>(std::lround(d.pose.yaw_rad / (std::numbers::pi / 2.0)));
  f.decision.estimate = {static_cast<Heading>(((quarter % 4) + 4) % 4), d.cell, d.estimate.best.mass};
  f.decision.confidence = d.estimate.best.mass;
  f.path = nav.path_cells();
  std::vector<double> mass(sc.coarse.cells().size(), 0.0);
  const ParticleFilter& pf = nav.filter();
  for (std::size_t i = 0; i < pf.size(); ++i) {
    const CellIndex c{static_cast<int>(std::floor(pf.y_cells()[i])), static_cast<int>(std::floor(pf.x_cells()[i]))};
    if (sc.coarse.in_bounds(c)) mass[sc.coarse.index(c)] += pf.weights()[i];
  }
  f.belief.push_back(std::move(mass));
  f.layer_headings.push_back(Heading::kEast);
  ContinuousFrame cf;
  cf.mode = continuous_mode_name(d.mode);
  const double s = d.scale_m_per_cell;
  cf.est_x_cells = d.pose.x_m / s;
  cf.est_y_cells = -d.pose.y_m / s;
  cf.est_yaw_deg = d.pose.yaw_rad * 180.0 / std::numbers::pi;
  const MapPose t = map_pose_of(sc.reg, sim.pose());
  cf.true_x_cells = t.x_cells;
  cf.true_y_cells = t.y_cells;
  cf.true_yaw_deg = t.yaw_rad * 180.0 / std::numbers::pi;
  cf.position_error_cells = std::hypot(cf.est_x_cells - t.x_cells, cf.est_y_cells - t.y_cells);
  cf.yaw_error_deg = std::abs(wrap_angle_rad(d.pose.yaw_rad - t.yaw_rad)) * 180.0 / std::numbers::pi;
  cf.updated = d.filter_updated;
  cf.confident = d.estimate.confident;
  cf.mass = d.estimate.best.mass;
  cf.second_mass = d.estimate.second_mass;
  cf.position_std_cells = d.estimate.best.position_std_cells;
  cf.particles = d.particles;
  cf.injected = d.injected;
  cf.log_evidence = d.log_evidence;
  cf.fit_fast = pf.log_fit_fast();
  cf.fit_slow = pf.log_fit_slow();
  cf.scale_m_per_cell = s;
  const double true_scale = std::sqrt(sc.scale_truth_m_per_cell[0] * sc.scale_truth_m_per_cell[1]);
  cf.truth_log_lik = pf.scan_log_likelihood(scan, t.x_cells, t.y_cells, t.yaw_rad, true_scale);
  cf.estimate_log_lik = pf.scan_log_likelihood(scan, cf.est_x_cells, cf.est_y_cells, d.pose.yaw_rad, s);
  cf.linear_mps = d.linear_mps;
  cf.angular_radps = d.angular_radps;
  f.continuous = cf;
  return f;
}

void navigate_continuous(const Scenario& sc, const StartGoal& sg, WorldSim& sim, TrialResult& res,
                         std::mt19937_64& rng, std::vector<TrialFrame>* frames) {
  LockstepRobot robot(sim, sc.lockstep);
  ContinuousNavigator nav(sc.coarse, sc.cnav, sg.goal, rng());
  std::unique_ptr<WorkerPool> pool;
  if (sc.filter_threads > 1) {
    pool = std::make_unique<WorkerPool>(sc.filter_threads);
    nav.set_parallel(pool.get());
  }
  Scan scan;
  ContinuousDecision d;
  int converged_since = -1;
  std::vector<double> pos_err, yaw_err;
  auto errors = [&](const ContinuousDecision& dec, const Pose2& truth) {
    const MapPose t = map_pose_of(sc.reg, truth);
    const double s = dec.scale_m_per_cell;
    const double ex = dec.pose.x_m / s, ey = -dec.pose.y_m / s;
    return std::pair{std::hypot(ex - t.x_cells, ey - t.y_cells),
                     std::abs(wrap_angle_rad(dec.pose.yaw_rad - t.yaw_rad)) * 180.0 / std::numbers::pi};
  };
  CellIndex goal = sg.goal;
  int budget_end = res.budget;
  for (int step = 0;; ++step) {
    if (step == sc.kidnap_at_step && step > 0) {
      const Pose2 was = sim.pose();
      const Pose2 to = draw_kidnap_pose(sc, sg, was, rng);
      sim.set_pose(to);
      if (to.position_m != was.position_m) res.kidnapped_at_step = step;
      converged_since = -1;
    }
    sim.scan(scan);
    robot.use_scan(scan);
    const rt::PlanarPose& o = robot.odometry_pose();
    d = nav.step(Pose2(o.x_m, o.y_m, o.yaw_rad), scan);
    const auto [pe, ye] = errors(d, sim.pose());
    const CellIndex truth_cell = sc.reg.cell_of(sim.pose().position_m);
    const bool loc = chebyshev(truth_cell, d.cell) <= 1 && ye < 45.0;
    converged_since = loc ? (converged_since < 0 ? step : converged_since) : -1;
    if (d.estimate.confident) {
      pos_err.push_back(pe);
      yaw_err.push_back(ye);
    }
    if (res.kidnapped_at_step && !res.recovered_after_steps && pe <= 1.0 && ye <= 15.0) {
      res.recovered_after_steps = step - *res.kidnapped_at_step;
    }
    res.steps_off_map += sc.coarse.is_free(truth_cell) ? 0 : 1;
    if (d.rival.checked) {
      ++res.rival_checks;
      res.rivals_found += d.rival.contested ? 1 : 0;
      res.rivals_found_when_right += d.rival.contested && pe <= 1.0 && ye <= 15.0 ? 1 : 0;
    }
    if (frames) frames->push_back(continuous_frame(step, sim, sc, d, nav, scan));
    if (d.mode == ContinuousMode::kArrived) {
      const bool there = chebyshev(truth_cell, goal) <= 1;
      if (!there || res.goals_completed + 1 >= sc.goals) {
        res.declared_arrival = true;
        break;
      }
      ++res.goals_completed;  // on to the next goal, from here
      const std::optional<std::pair<CellIndex, int>> next = draw_next_goal(sc, sg, truth_cell, rng);
      if (!next) break;
      goal = next->first;
      nav.set_goal(goal);
      res.final_goal = goal;
      budget_end = step + 5 * std::max(500, 4 * next->second + 200);
    }
    if (step >= budget_end) break;
    const CommandOutcome c = robot.drive_for(
        rt::Command::twist(0, d.linear_mps, d.angular_radps, 2.0 * sc.continuous_period_s), sc.continuous_period_s);
    res.collisions += c.collided ? 1 : 0;
    res.timeouts += c.kind == rt::EventKind::kTimeout ? 1 : 0;
    res.steps = step + 1;
  }
  robot.run(rt::Command::stop(0));
  res.distance_m = robot.true_distance_m();
  res.sim_seconds = robot.sim_seconds();
  res.control_ticks = robot.ticks();
  const auto [pe, ye] = errors(d, sim.pose());
  res.localized = chebyshev(sc.reg.cell_of(sim.pose().position_m), d.cell) <= 1 && ye < 45.0;
  if (res.localized) res.steps_to_converge = converged_since;
  res.ambiguous = !res.declared_arrival && d.ambiguous;
  res.final_estimate = d.cell;
  if (!pos_err.empty()) {
    res.median_position_error_cells = median(pos_err);
    res.median_yaw_error_deg = median(yaw_err);
  }
  res.scale_estimate_m_per_cell = {d.scale_m_per_cell, d.scale_m_per_cell};
  res.scale_truth_m_per_cell = sc.scale_truth_m_per_cell;
  res.scale_estimated = sc.scale_estimated;
}

}  // namespace

const char* navigator_kind_name(NavigatorKind k) {
  switch (k) {
    case NavigatorKind::kDiscrete: return "discrete";
    case NavigatorKind::kContinuous: return "continuous";
  }
  return "?";
}

const char* motion_mode_name(MotionMode m) {
  switch (m) {
    case MotionMode::kPhysics: return "physics";
    case MotionMode::kDiscrete: return "discrete";
  }
  return "?";
}

Pose2 trial_start_pose(const Scenario& sc, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return draw_start_goal(sc, rng).start;
}

TrialResult run_trial(const Scenario& sc, std::uint64_t seed, std::vector<TrialFrame>* frames) {
  std::mt19937_64 rng(seed);
  const StartGoal sg = draw_start_goal(sc, rng);
  TrialResult res;
  res.seed = seed;
  res.start = sg.start_cell;
  res.goal = sg.goal;
  res.start_yaw_rad = sg.start.yaw_rad;
  res.start_heading = sc.reg.heading_of(sg.start.yaw_rad);
  res.shortest_path_cells = sg.shortest;
  res.shortest_path_octile_cells = octile_distances(sc.coarse, sg.start_cell)[sc.coarse.index(sg.goal)];
  res.budget = sc.budget > 0 ? sc.budget : std::max(500, 4 * sg.shortest + 200);
  res.final_goal = sg.goal;
  res.goals_requested = sc.goals;

  WorldSim sim(sc.world, sc.sim, rng());
  sim.set_pose(sg.start);
  if (sc.navigator == NavigatorKind::kContinuous) {
    // A step is one twist of continuous_period_s: the discrete budget's actions take several.
    if (sc.budget <= 0) res.budget *= 5;
    navigate_continuous(sc, sg, sim, res, rng, frames);
  } else if (sc.motion == MotionMode::kPhysics) {
    PhysicsExecutor exec(sc, sim);
    navigate(sc, sg, sim, exec, res, rng, frames);
  } else {
    DiscreteExecutor exec(sc, sim, rng);
    navigate(sc, sg, sim, exec, res, rng, frames);
  }
  res.final_cell = sc.reg.cell_of(sim.pose().position_m);
  res.reached_goal = chebyshev(res.final_cell, res.final_goal) <= 1;
  if (res.success()) ++res.goals_completed;
  if (res.success() && sc.goals == 1) {
    // Against the path with diagonal steps, which a driving robot can take and a stepping one
    // cannot: the measure of how direct it was, whichever navigator.
    const double taken_cells = res.distance_m / sc.cell_size_m;
    const double shortest = res.shortest_path_octile_cells;
    res.spl = shortest > 0.0 ? shortest / std::max(shortest, taken_cells) : 0.0;
  }
  return res;
}

}  // namespace cmn::sim
