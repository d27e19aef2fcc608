#include "tools/cmn-sim/trial.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <tuple>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "estimators/wall_direction.hpp"

namespace cmn::sim {

namespace {

constexpr int kMinStartGoalCells = 3;
constexpr int kMaxDrawAttempts = 10000;

struct StartGoal {
  Pose2 start;
  CellIndex start_cell, goal;
  int shortest = 0;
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
    return {Pose2(p.x(), p.y(), yaw(rng)), start_cell, goal, d};
  }
  throw std::runtime_error("could not draw a reachable start and goal");
}

bool localized_at(const Scenario& sc, const Decision& d, const Pose2& truth) {
  const CellIndex cell = sc.reg.cell_of(truth.position_m);
  return chebyshev(cell, d.estimate.cell) <= 1 && sc.reg.heading_of(truth.yaw_rad) == d.estimate.heading;
}

// The robot's controller pivots to absolute cardinal yaws in its odometry frame, so pivot
// errors do not add up; only odometry's own drift does.
struct HeadingKeeper {
  double target_yaw_rad = 0.0;
  double odom_error_rad = 0.0;
};

void align_with_walls(WorldSim& sim, Scan& scan, HeadingKeeper& keeper) {
  sim.scan(scan);
  const std::optional<double> wall = dominant_wall_direction_rad(scan, WallDirectionParams{});
  if (wall) sim.pivot(*wall);  // the wall's direction becomes the robot's forward, one of four
  keeper.target_yaw_rad = sim.pose().yaw_rad;  // odometry frame reset: this is "east"
}

MoveResult execute(const Scenario& sc, WorldSim& sim, HeadingKeeper& keeper, const Decision& d,
                   std::mt19937_64& rng) {
  const Action a = d.action;
  if (d.heading_trim_rad != 0.0) {
    // The walls say where the cardinal frame is: from here on the odometry yaw at which the
    // robot lines up with them is the target, and the robot turns onto it now.
    keeper.target_yaw_rad = sim.pose().yaw_rad + keeper.odom_error_rad + d.heading_trim_rad;
    sim.pivot(d.heading_trim_rad);
  }
  if (a == Action::kForward) return sim.forward(sc.nav.step_m);
  keeper.target_yaw_rad += a == Action::kTurnLeft ? std::numbers::pi / 2 : -std::numbers::pi / 2;
  keeper.odom_error_rad += std::normal_distribution<double>(0.0, sc.odom_yaw_drift_sigma_rad)(rng);
  const double believed_yaw = sim.pose().yaw_rad + keeper.odom_error_rad;
  sim.pivot(wrap_angle_rad(keeper.target_yaw_rad - believed_yaw));
  return {};
}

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
  res.budget = sc.budget > 0 ? sc.budget : std::max(500, 4 * sg.shortest + 200);

  WorldSim sim(sc.world, sc.sim, rng());
  sim.set_pose(sg.start);
  DiscreteNavigator nav(sc.coarse, sc.nav, sg.goal);
  Scan scan;
  HeadingKeeper keeper;
  align_with_walls(sim, scan, keeper);

  Decision d;
  int converged_since = -1;
  for (int step = 0;; ++step) {
    sim.scan(scan);
    d = nav.step(scan);
    const bool loc = localized_at(sc, d, sim.pose());
    res.steps_off_map += sc.coarse.is_free(sc.reg.cell_of(sim.pose().position_m)) ? 0 : 1;
    converged_since = loc ? (converged_since < 0 ? step : converged_since) : -1;
    if (frames) frames->push_back(frame_of(step, sim, sc, d, nav));
    if (d.mode == NavMode::kArrived) {
      res.declared_arrival = true;
      break;
    }
    if (step >= res.budget) break;
    const MoveResult m = execute(sc, sim, keeper, d, rng);
    // The robot knows how far it went from its odometry, which has its own error.
    const double odometry_m =
        m.distance_m * (1.0 + std::normal_distribution<double>(0.0, sc.odom_distance_sigma_fraction)(rng));
    nav.executed(d.action, odometry_m, m.collided);
    res.distance_m += m.distance_m;
    res.collisions += m.collided ? 1 : 0;
    res.steps = step + 1;
  }
  res.localized = localized_at(sc, d, sim.pose());
  if (res.localized) res.steps_to_converge = converged_since;
  res.final_cell = sc.reg.cell_of(sim.pose().position_m);
  res.final_estimate = d.estimate.cell;
  res.reached_goal = chebyshev(res.final_cell, sg.goal) <= 1;
  if (res.success()) {
    const double taken_cells = res.distance_m / sc.cell_size_m;
    res.spl = sg.shortest / std::max<double>(sg.shortest, taken_cells);
  }
  return res;
}

}  // namespace cmn::sim
