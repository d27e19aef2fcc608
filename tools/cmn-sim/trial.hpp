#pragma once
// One cmn-sim trial: a robot dropped at a random pose with an unknown heading on a world map,
// navigating with the discrete CMN loop on a coarse map of it until it declares arrival or runs
// out of steps. Deterministic for a seed.
//
// Two ways to carry out the navigator's actions (MotionMode):
//  - physics (the default): each action becomes pivot_to / forward commands in the odometry
//    frame, executed by the real control law against continuous physics in lockstep
//    (tools/cmn-sim/lockstep_robot.hpp); the distance the navigator is told is what the wheel
//    odometry measured;
//  - discrete: WorldSim's noisy forward() and pivot() actions, with odometry's error drawn per
//    action (the original, fast model).

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "daemon/continuous_navigator.hpp"
#include "daemon/navigator.hpp"
#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"
#include "estimators/depth_occupancy.hpp"
#include "estimators/observation.hpp"
#include "hal/sim/depth_camera_sim.hpp"
#include "hal/sim/world_sim.hpp"
#include "tools/cmn-sim/lockstep_robot.hpp"

namespace cmn::sim {

enum class MotionMode : std::uint8_t { kPhysics, kDiscrete };
const char* motion_mode_name(MotionMode m);

// Which CMN loop drives: the discrete one (stop, measure, one action) or the continuous one
// (particle filter and path tracking, a timed twist every continuous_period_s; physics only).
enum class NavigatorKind : std::uint8_t { kDiscrete, kContinuous };
const char* navigator_kind_name(NavigatorKind k);

// Everything trials share; built once, read by every worker thread.
// The trials' depth camera (hal/sim/depth_camera_sim.hpp).
inline SimDepthCameraParams trial_camera(double height_m = 0.6) { return decimated_d435(height_m); }
// Its frames to rays: azimuth bins as wide as its columns are apart (87 degrees over 212).
inline DepthOccupancyParams trial_depth_occupancy(const SimDepthCameraParams& c = trial_camera()) {
  DepthOccupancyParams p;
  p.intrinsics = decimated_intrinsics(c.intrinsics, c.decimation);
  p.mount = c.mount;
  p.bin_rad = 0.0075;
  return p;
}

struct Scenario {
  WorldMap world;
  CoarseMap coarse;       // unknown cells already occupied
  Registration reg;
  SimParams sim;
  NavigatorParams nav;
  double cell_size_m = 0.0;  // world metres per coarse cell (from the affine), for SPL
  // World metres per step along the coarse map's columns (x) and rows (y), from the affine.
  std::array<double, 2> scale_truth_m_per_cell{0.0, 0.0};
  bool scale_estimated = false;  // the robot estimates the scale (a range, not one known value)
  // Per coarse cell: some world point inside it has room for the robot (a goal must be reachable
  // in the world, not only on the map).
  std::vector<std::uint8_t> cell_has_room;
  std::vector<Eigen::Vector2d> room_points;   // world points (pixel centres) where the robot fits
  std::vector<CellIndex> room_point_cells;    // the free coarse cell of each
  // The connected region of the world (4-connected pixels where the robot fits) of each room
  // point: a start and a goal must be joined in the world, not only on the coarse map, where a
  // gap narrower than the robot can still be a free cell.
  std::vector<int> room_point_region;
  std::vector<int> component;                 // free-space component of each coarse cell, -1 if none
  MotionMode motion = MotionMode::kPhysics;
  NavigatorKind navigator = NavigatorKind::kDiscrete;
  ContinuousNavigatorParams cnav;    // the continuous navigator's (its scale prior set by the caller)
  double continuous_period_s = 0.2;  // sim seconds per continuous iteration (one twist)
  int filter_threads = 1;            // per trial, for the particle filter's measurement
  // Continuous: goals in a row in one trial (the thesis's reason for the mode: run for ever).
  // After each arrival the next goal is drawn in the same world region; each goal gets its own
  // step budget. The trial succeeds when the last one is reached.
  int goals = 1;
  LockstepParams lockstep;  // physics mode: control law, odometry noise, rates
  // Discrete mode only (physics mode has WheelOdometry's errors, lockstep.odometry):
  double odom_yaw_drift_sigma_rad = 0.0087;  // per pivot (0.5 degrees), odometry's own error
  double odom_distance_sigma_fraction = 0.02;  // odometry's distance error, fraction of the distance
  int budget = 0;                            // 0: max(500, 4 x shortest path + 200)
  // Before this step (> 0; 0: never) the robot is carried elsewhere without being told
  // (draw_kidnap_pose in trial.cpp): the filter must notice and recover.
  int kidnap_at_step = 0;
  // Issue 13: what the discrete filter measures with. Depth and fused take a 4-view panorama
  // (ActionExecutor::panorama) whenever the navigator measures, with `camera` in the simulated
  // world (LiDAR-hidden obstacles are table tops to it) and `depth` to reduce its frames.
  Perception perception = Perception::kLidar;
  SimDepthCameraParams camera = trial_camera();
  DepthOccupancyParams depth = trial_depth_occupancy();
  std::optional<CellIndex> fixed_goal;
  std::vector<int> fixed_goal_regions;  // the world regions with room inside the fixed goal cell
};

// A continuous step's filter state, for --trace: the estimate against the truth in cells of the
// coarse map (x along columns, y down rows), and the recovery's averages.
struct ContinuousFrame {
  const char* mode = "";  // continuous_mode_name
  double est_x_cells = 0.0, est_y_cells = 0.0, est_yaw_deg = 0.0;
  double true_x_cells = 0.0, true_y_cells = 0.0, true_yaw_deg = 0.0;
  double position_error_cells = 0.0, yaw_error_deg = 0.0;
  bool updated = false, confident = false;
  double mass = 0.0, second_mass = 0.0, position_std_cells = 0.0;
  std::size_t particles = 0, injected = 0;
  double log_evidence = 0.0, fit_fast = 0.0, fit_slow = 0.0;  // nats
  double scale_m_per_cell = 0.0;
  // This step's scan scored at the true pose (true scale) and at the estimate: which the map
  // prefers, whatever the particles found.
  double truth_log_lik = 0.0, estimate_log_lik = 0.0;  // nats
  double linear_mps = 0.0, angular_radps = 0.0;
};

struct TrialFrame {  // what --render and --trace draw
  int step = 0;
  Pose2 true_pose;
  CellIndex true_cell;
  Decision decision;
  std::vector<CellIndex> path;
  std::vector<std::vector<double>> belief;  // per layer
  std::vector<Heading> layer_headings;       // of each belief layer
  std::optional<ContinuousFrame> continuous; // set by the continuous navigator
};

struct TrialResult {
  std::uint64_t seed = 0;
  CellIndex start, goal;
  Heading start_heading = Heading::kEast;
  double start_yaw_rad = 0.0;
  int shortest_path_cells = 0;             // 4-connected steps, start cell to goal cell
  double shortest_path_octile_cells = 0.0; // with diagonal steps (octile_distances): SPL's reference
  int budget = 0;
  bool reached_goal = false;
  bool declared_arrival = false;
  // The run ended without arrival while two places explained the robot's view about equally
  // (Decision::ambiguous): outcome "ambiguous", never an arrival.
  bool ambiguous = false;
  bool localized = false;
  int steps = 0;
  std::optional<int> steps_to_converge;
  double distance_m = 0.0;
  int collisions = 0;
  int forward_actions = 0;  // decisions to drive forward (collisions per 1,000 of them: issue 13)
  int panoramas = 0;        // depth panoramas taken (Scenario::perception depth or fused)
  // The continuous navigator's checks for rivals before an arrival (ParticleFilter::check_rivals):
  // made, contested, and contested while the estimate was within a cell of the truth after all.
  int rival_checks = 0;
  int rivals_found = 0;
  int rivals_found_when_right = 0;
  // Steps at which the robot stood in a cell the coarse map calls occupied (the filter cannot
  // hold it there): a measure of how well the coarse map fits the world.
  int steps_off_map = 0;
  std::optional<int> kidnapped_at_step;  // Scenario::kidnap_at_step, when it happened
  // Continuous navigator: the estimate's error against the truth over the iterations at which
  // the filter was confident (medians; none when it never was), and how long after a kidnapping
  // the estimate was back within one cell and 15 degrees.
  std::optional<double> median_position_error_cells;
  std::optional<double> median_yaw_error_deg;
  std::optional<int> recovered_after_steps;
  CellIndex final_goal;     // the goal the trial ended on (the first, unless Scenario::goals > 1)
  int goals_requested = 1;
  int goals_completed = 0;  // reached and declared, in a row
  // Physics mode (0 in discrete mode): simulated time and control periods of the whole trial,
  // and commands that ended in a timeout (the controller's own or the safety cap).
  double sim_seconds = 0.0;
  std::uint64_t control_ticks = 0;
  int timeouts = 0;
  CellIndex final_cell;      // where the robot really ended
  CellIndex final_estimate;  // where it believed it was
  double spl = 0.0;
  // The robot's final scale estimate (metres per cell along columns, rows) and the truth.
  std::array<double, 2> scale_estimate_m_per_cell{0.0, 0.0};
  std::array<double, 2> scale_truth_m_per_cell{0.0, 0.0};
  bool scale_estimated = false;
  // Both axes of the estimate within 10% of the truth.
  bool scale_within_10pct() const {
    for (int a = 0; a < 2; ++a) {
      const auto i = static_cast<std::size_t>(a);
      if (!(std::abs(scale_estimate_m_per_cell[i] / scale_truth_m_per_cell[i] - 1.0) <= 0.1)) return false;
    }
    return true;
  }
  bool success() const { return reached_goal && declared_arrival; }
};

// Throws std::runtime_error when no start/goal pair can be drawn (checked up front by callers
// with `has_reachable_pair`).
// The world pose trial `seed` starts from (what run_trial draws first).
Pose2 trial_start_pose(const Scenario& scenario, std::uint64_t seed);

TrialResult run_trial(const Scenario& scenario, std::uint64_t seed,
                      std::vector<TrialFrame>* frames = nullptr);

// Fills the room and component tables; returns false when no two cells with room are connected
// on the coarse map (no trial can be drawn).
bool prepare_scenario(Scenario& scenario);

}  // namespace cmn::sim
