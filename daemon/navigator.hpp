#pragma once
// The discrete CMN loop, one iteration at a time, as pure code (no clocks, no devices): the
// simulator drives it in lockstep, the daemon's worker drives it from live data.
//
//   Decision d = nav.step(scan);     // measure (if the robot has moved since the last one), decide
//   ... execute d.action ...
//   nav.executed(d.action, travelled_m, blocked);   // predict with what the robot really did
//
// Measure, then predict: the measurement at x_t weights the belief over x_t, and only then does
// the executed action move the belief to x_{t+1} (the thesis applies it one step late).

#include <cstdint>
#include <string>
#include <vector>

#include "daemon/planning/actions.hpp"
#include "daemon/planning/astar.hpp"
#include "daemon/planning/belief_action.hpp"
#include "daemon/planning/information_explorer.hpp"
#include "estimators/discrete_bayes_filter.hpp"
#include "estimators/local_occupancy.hpp"
#include "estimators/map_symmetry.hpp"
#include "estimators/scale_bank.hpp"
#include "estimators/scan.hpp"
#include "estimators/scan_coverage.hpp"
#include "estimators/scan_occupancy.hpp"

namespace cmn {

struct PolicyParams {
  // Below this mass of the estimate's cell (all headings) the robot explores; the planner takes
  // over above it. The thesis used 0.005 to explore and 0.7 to trust. Planning from a weak
  // estimate leads the robot away from where it could learn more, but exploring whenever the
  // mass spreads along a long corridor drives it to the corridor's end (docs/accuracy.md §5:
  // with the belief-weighted planner and sub-cells, 0.3 beats 0.6 on nav2_warehouse and
  // mit_building31 and ties elsewhere; 0 and 0.1 are far worse).
  double explore_below_p = 0.3;
  // The estimate's mass is summed over the cells within this many cells of it (Chebyshev), in
  // the estimate's heading layer: along a corridor the belief spreads over neighbouring cells,
  // and planning from any of them leads the same way.
  int confidence_radius_cells = 0;
  // Arrival also needs the estimate itself on the goal cell, not only the goal area's mass.
  bool arrival_needs_estimate_on_goal = true;
  // Arrival is declared when the estimate is the goal cell and the belief mass within one cell
  // of the goal (all headings) is at least this.
  double arrive_above_p = 0.9;
  // The front-centre ninth of the local occupancy more than this occupied: a wall is ahead.
  double wall_ahead_fraction = 0.25;
  // After this many turns in a row the robot drives forward if it can (no turning in place
  // between symmetric hypotheses).
  int max_consecutive_turns = 3;
  // The estimate changes only when a new cell beats it by this factor (hysteresis).
  double estimate_switch_ratio = 1.5;
  // Choose the action that is best on average over the belief (QMDP, daemon/planning/
  // belief_action.hpp) rather than the first step of the estimate's A* path.
  bool belief_planning = true;
  // Heading trim from the walls: when the scan's dominant wall direction is within this of the
  // robot's axes, Decision::heading_trim_rad says how far to turn to line up with them (the map is
  // drawn along the walls, so the walls are the true cardinal frame; odometry's yaw drifts and a
  // pivot lands a few degrees off). 0 disables. 16 degrees catches a quarter-turn pivot's error up
  // to 5 sigma (3 degrees sigma): at 8 degrees one pivot in a few hundred escaped the trim and the
  // robot then drove diagonally across rows for the rest of the trial (nav2_depot 200 trials: 87.5%
  // at 8 degrees, 90.0% at 16, docs/accuracy.md §5).
  double heading_trim_max_rad = 0.2793;  // 16 degrees
  // Until the first trim (at start, and after relocalize()), line up with the walls at any angle
  // up to 44 degrees: a robot is put down facing anywhere, and the trim above never catches a
  // start 16-45 degrees off the walls, so the robot drove diagonally across rows for the whole
  // trial while the filter moved it along them (7 of 8 failures in 60 nav2_depot trials started
  // more than 16 degrees off). A trim never changes the nearest cardinal heading, so it is safe
  // while the heading is unknown; after that, a large one is more often a diagonal wall.
  bool align_at_start = true;
  // Arrival is also declared when the goal area's mass is high, the estimate is next to the goal
  // facing it and the way ahead is blocked: the robot cannot get closer, and a one-cell error of
  // the estimate across a wall (it is often one cell off near a cell's border) is the likelier
  // reading of a blocked step into a free goal.
  bool arrive_when_goal_blocked = true;
  // When the estimate reaches the goal but the belief is not confident enough to declare arrival
  // (the mass spreads along a featureless corridor), drive on until a wall is ahead, where the scan
  // says more, and come back: oscillating around the goal adds odometry noise and no evidence.
  bool seek_evidence_at_goal = true;
  // Arrival must hold on this many measurements from different spots (the robot moves on once
  // between them): one scan that happens to fit the goal area is not enough.
  int arrival_confirmations = 1;
  // Map symmetries: a rotation of the map that keeps at least this share of its free cells on free
  // cells makes a goal whose image is elsewhere ambiguous (0: never).
  double symmetry_agreement = 0.95;
  // A second cluster of the belief (3 or more cells from the estimate) holding at least this share
  // of the estimate's cluster mass (cells within 2) makes the belief ambiguous, once the two hold
  // half the mass between them.
  double rival_ratio = 0.5;
};

// The filter's defaults, tuned for LiDAR local occupancy (each measured with cmn-sim,
// docs/accuracy.md §5): a sharper likelihood (gamma 3; the prototype found 4 better than the
// thesis's 1, and with sub-cells 3 makes fewer false arrivals than 4); a 5 x 5 patch, which sees more of the scan than the thesis's 3 x 3; and 3 x 3
// sub-cell states per cell, so the position inside a cell follows odometry instead of being
// forgotten at every step.
inline DbfParams navigator_filter_defaults() {
  DbfParams p;
  p.gamma = 3.0;
  p.patch_cells = 5;
  p.subcells = 3;
  return p;
}

// The thesis's cell: a 1.28 m local grid over 3 cells.
inline constexpr double kDefaultCellM = 1.28 / 3.0;

struct NavigatorParams {
  DbfParams filter = navigator_filter_defaults();
  // The local grid spans the filter's patch of cells of kDefaultCellM: 128 px, 2.13 m.
  LocalOccupancyParams grid{128, 5 * kDefaultCellM / 128};
  ScanOccupancyParams rays;
  // A depth panorama measured without the LiDAR: the thesis's corner fill for the gaps between
  // its views (estimators/observation.hpp).
  bool depth_corner_fill = true;
  CornerFillParams corners;
  PolicyParams policy;
  // How far one forward action drives, metres. The scale of the map is unknown; CMN assumes the
  // local grid spans the patch, so one cell is grid side / patch cells (0.427 m by default).
  double step_m = kDefaultCellM;
  // A forward action moves the belief by travelled / assumed cell size cells.
  double assumed_cell_m = kDefaultCellM;
  // The map's scale as part of the state (estimators/scale_bank.hpp). Unset (the default): the
  // scale is assumed_cell_m, one filter. A range: a bank of filters over it, the grid's span and
  // each forward step following the current estimate (one step = one estimated cell), and
  // step_m / assumed_cell_m only the starting point.
  ScaleBankParams scale;
  // The odometry's distance error, sigma as a fraction of the distance, for the prediction.
  double odometry_sigma_fraction = 0.03;
  // A scan from the same spot after a pivot is the same evidence counted again: measure only
  // after the robot has translated at least this far since the last measurement.
  double measure_after_m = 0.05;
  double uniform_mix = 0.0;  // per iteration, for recovery from a kidnapping
  // Recovery when the truth's mass has collapsed: when a measurement's evidence (the scan's
  // average likelihood under the belief) falls below exp(collapse_log_ratio) times its average
  // over the states scored, as if the belief were uniform (ScaleBank::last_log_uniform_evidence),
  // the belief sits where the scan fits worse than at a random place, and collapse_mix of uniform
  // is mixed in. A triggered mix, not uniform_mix's constant one: while tracking holds, nothing is
  // spent. Only once the belief had settled (the last estimate's mass at least
  // PolicyParams::explore_below_p): with the scale still open, triggering on the broad belief
  // halved nav2_depot's success (30 trials at 0.4 m, no scale given: 30% -> 17%).
  // collapse_mix 0 disables. Decision::recovering reports it.
  // After a kidnapping on aws_small_house the evidence fell only 5-20% below the uniform one
  // (cmn-sim --trace: log_evidence, log_uniform_evidence) before the belief settled on another
  // wrong place, while tracking holds it 40-120% above: hence a threshold just below 0.
  double collapse_log_ratio = -0.05;  // < 0
  double collapse_mix = 0.3;          // in [0, 1)
  // The same mix when a measurement's log evidence falls more than fit_drop_nats below its own
  // running average (weight fit_alpha per measurement, over the measurements while the belief is
  // settled and not triggered; restarted when it settles again). After a kidnapping on
  // aws_small_house at step 50 the uniform evidence fell with the belief's (the new place fits
  // badly anywhere: log_evidence -1.05 / -0.62 against log_uniform_evidence -1.20 / -0.93, seeds 14
  // and 16), so the collapse rule never fired, while the evidence fell 0.4-1.0 nats below the
  // -0.0 to -0.27 it had held while tracking. 0.2 against 0 (cmn-sim, 0.4 m, seed 1, discrete
  // motion), kidnapped at step 50, 50 trials, recovered within 100 steps: aws_small_house 78% ->
  // 95.5%, tb3_office 82% -> 91%; not kidnapped, 100 trials, the cost of mixing on a scan that only
  // fits worse: scale given aws_small_house 100 -> 99%, tb3_office 99 -> 99%, nav2_depot 94 -> 93%;
  // scale unknown 100 -> 98%, 95 -> 94%, 30 -> 26% (each within the other's interval). Waiting for
  // two low scans in a row recovered less (93%, 86%) and cost about as much. It was off by
  // default for a while: cmnd on cmn-hw emulate's Locobot (tests/daemon/emulated_robot_test.cpp)
  // once did not arrive within 400 s with it (111 s without; whether the machine was busy then
  // is not known). On an idle machine it arrives in 138 s with it, 110 s with fit_drop_sigmas 3
  // as well (one run each). Allowing it only from a 0.6 estimate mass lost the recovery (83%,
  // 82%). 0 disables.
  double fit_drop_nats = 0.2;   // >= 0; see above
  double fit_alpha = 0.1;       // in (0, 1]
  // The fall must also exceed this many standard deviations of the fit about its running
  // average (the same weight): a scan that fits worse only as much as scans have been varying
  // is not a kidnapping. 0: the fixed fit_drop_nats alone.
  double fit_drop_sigmas = 3.0;  // >= 0
  // The robot's footprint radius: a forward action is only taken when the scan shows the corridor
  // it would sweep (one step plus the radius ahead, the radius plus this margin to each side) clear.
  double robot_radius_m = 0.18;
  double clearance_margin_m = 0.03;
  // A scan that is blind ahead (too few valid returns: estimators/scan_coverage.hpp) is a wall
  // ahead, not a clear way: the same rule the control loop's obstacle stop applies.
  ScanCoverageParams coverage;
  // A forward move that ends this short of the step (a bump) marks the cell ahead as blocked for
  // the planner for `blocked_memory_steps` iterations: the map said free, the world did not.
  double blocked_below_fraction = 0.5;
  int blocked_memory_steps = 60;
  // While exploring (the estimate's mass below PolicyParams::explore_below_p), take the first
  // action of the short plan whose views would tell the most probable states apart
  // (daemon/planning/information_explorer.hpp) instead of driving on until a wall; when no plan
  // tells them apart, drive on as before. Its patch_cells is the filter's. Off: measured at 100
  // trials (scale given, docs/accuracy.md §5) it converged later on all three maps tried and won
  // only on mit_building31 (63% -> 69%, false arrivals 1% -> 4%), losing on willow_garage (75% ->
  // 67%) and nav2_depot (94% -> 88%): a one-cell difference in a 5 x 5 view counts as telling two
  // places apart, which the filter's soft likelihood barely does.
  bool seek_information = false;
  InformationExplorerParams explorer;
};

// The same parameters with a scale hint: the local grid is made to span the filter's patch
// (three cells of `cell_m` by default; keeping its pixel count) and one forward action drives one
// cell. CMN's comparison
// assumes exactly that; with the default 1.28 m grid it breaks once the map's cells are more
// than about 25% off 0.43 m (docs/accuracy.md, cell-size sweep).
NavigatorParams scaled_to_cell(NavigatorParams params, double cell_m);
// The map's scale is unknown: estimate it over [min_m, max_m] metres per cell, with a prior
// centred on `hint_m` when it is > 0 (a rough hint; it may be off by 2x). The grid and the step
// start at the hint, or at the range's geometric mean.
NavigatorParams with_unknown_scale(NavigatorParams params, double min_m, double max_m, double hint_m = 0.0,
                                   bool per_axis = false);

enum class NavMode : std::uint8_t { kExploring, kPlanning, kArrived, kUnreachable };
const char* nav_mode_name(NavMode m);

struct Decision {
  NavMode mode = NavMode::kExploring;
  Action action = Action::kForward;
  Hypothesis estimate;
  double confidence = 0.0;        // mass around the estimate (PolicyParams::confidence_radius_cells)
  bool measured = false;          // this iteration's scan was applied to the filter
  bool wall_ahead = false;         // the forward corridor is not clear
  // Turn by this much (counter-clockwise) before the action to line up with the walls; 0 when
  // the walls do not say (PolicyParams::heading_trim_max_rad).
  double heading_trim_rad = 0.0;
  // How far a forward action should drive: one cell along the estimate's heading at the current
  // scale estimate (NavigatorParams::step_m when the scale is known).
  double forward_m = 0.0;
  ScaleEstimate scale;  // metres per cell, the bank's estimate (the known scale when there is one)
  // When measured: log of the scan's average likelihood under the belief (ScaleBank::last_log_evidence),
  // and the same under a uniform belief (ScaleBank::last_log_uniform_evidence).
  double log_evidence = 0.0;
  double log_uniform_evidence = 0.0;
  bool recovering = false;  // this measurement looked like a lost truth: NavigatorParams::collapse_mix applied
  // Two places explain what the robot has seen about equally: the goal's area has the mass but the
  // map maps it onto another place by a near-symmetry (estimators/map_symmetry.hpp), so arrival is
  // withheld; or a second cluster of the belief, away from the estimate, holds at least
  // PolicyParams::rival_ratio of its mass. The robot keeps exploring; a run that ends so is
  // "ambiguous", not an arrival.
  bool ambiguous = false;
  bool symmetric_goal = false;  // the first reason: the goal has a twin elsewhere, and the belief is at one of them
};

class DiscreteNavigator {
 public:
  // Throws std::invalid_argument for bad parameters, a goal that is not a free cell, or a map
  // with no free cell.
  DiscreteNavigator(const CoarseMap& map, const NavigatorParams& params, CellIndex goal);

  Decision step(const Scan& scan);
  // The same with the filter's measurement given apart from the scan (issue 13: a depth panorama,
  // or the LiDAR and the panorama fused): `measurement` is what the filter is told and what the
  // wall-ahead test looks at; `scan` still guards the corridor ahead and trims the heading. Only
  // a step that wants_measurement() applies it to the filter: the caller takes a panorama then,
  // and otherwise passes what it sees now (the camera's forward view). Throws
  // std::invalid_argument for a bad depth view, before the belief changed.
  Decision step(const Scan& scan, const Observation& measurement);
  // This step will measure (the robot has moved far enough since the last measurement).
  bool wants_measurement() const { return since_measure_m_ >= params_.measure_after_m; }
  void executed(Action action, double travelled_m, bool blocked);

  void set_goal(CellIndex goal);
  void relocalize();  // back to a uniform belief

  // The belief over states with the scale summed out.
  const DiscreteBayesFilter& filter() const { return bank_.marginal(); }
  const ScaleBank& scale_bank() const { return bank_; }
  ScaleEstimate scale_estimate() const;
  const LocalOccupancy& local_occupancy() const { return grid_; }
  const std::vector<CellIndex>& path() const { return path_; }
  CellIndex goal() const { return goal_; }

 private:
  Hypothesis update_estimate();
  bool lost_the_truth(const Decision& d);
  void rescale_grid(double cell_m);
  double goal_area_mass() const;
  bool goal_has_twin(bool confident_at_goal) const;
  double area_mass(CellIndex centre) const;  // within one cell, all headings
  bool belief_has_rival(const Hypothesis& best) const;
  bool blocked_facing_goal(const Hypothesis& est, bool wall) const;
  double estimate_mass(const Hypothesis& est) const;
  Action explore_action(bool wall);
  Action informative_action(bool wall);  // NavigatorParams::seek_information
  Action plan_action(const Hypothesis& est, bool wall, NavMode& mode);
  Action belief_plan_action(const Hypothesis& est, bool wall);
  BeliefActionValues belief_action_values();  // refreshes the goal's distance field when stale
  int layer_of(Heading h) const;
  Action break_turn_loop(Action a, bool wall) const;
  Action turn_toward_open_side();
  bool forward_clear(const Scan& scan) const;
  void remember_blocked(CellIndex c);
  void age_blocked();

  CoarseMap map_;
  NavigatorParams params_;
  ScaleBank bank_;
  double forward_m_ = 0.0;  // the last decision's forward distance
  CoarseMap plan_map_;  // map_ with the cells found blocked; the planner's view
  struct Blocked {
    CellIndex cell;
    int steps_left;
  };
  std::vector<Blocked> blocked_;
  AStar astar_;
  BeliefActionPlanner belief_planner_;
  InformationExplorer explorer_;
  std::vector<MapTwin> twins_;
  bool belief_planner_stale_ = true;  // the goal or the blocked cells changed
  LocalOccupancy grid_;
  ObservationDrawer drawer_;  // grid_'s
  CellIndex goal_;
  std::vector<CellIndex> path_;
  Hypothesis estimate_;
  bool have_estimate_ = false;
  bool aligned_ = false;  // PolicyParams::align_at_start: a trim has lined the robot up
  double last_confidence_ = 0.0;  // the last step's Decision::confidence (collapse_mix needs a settled belief)
  bool fit_started_ = false;      // fit_average_ holds the settled belief's log evidence
  double fit_average_ = 0.0;
  double fit_variance_ = 0.0;     // of the log evidence about fit_average_, the same weight
  double since_measure_m_ = 1e9;  // the first scan is always measured
  int consecutive_turns_ = 0;
  int arrival_votes_ = 0;  // measurements in a row that put the robot at the goal
  bool last_forward_blocked_ = false;
  bool seeking_evidence_ = false;  // PolicyParams::seek_evidence_at_goal, until a wall is ahead
  Turn last_turn_ = Turn::kLeft;
};

}  // namespace cmn
