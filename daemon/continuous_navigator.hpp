#pragma once
// Continuous CMN (seed §3.3, issue 12), one worker iteration at a time, as pure code: the
// particle filter over (x, y, yaw, scale) on the coarse map, A* from the estimate to the goal,
// and a path-tracking law that turns the path into a twist. The caller sends the twist as a
// timed twist and calls step() again with the odometry and scan of the next iteration.
//
//   ContinuousDecision d = nav.step(odometry_pose, scan);
//   ... send Command::twist(d.linear_mps, d.angular_radps, period) ...
//
// The filter updates only once the robot has moved update_min_d_m or turned update_min_a_rad
// since the last update (AMCL's gate); between updates the estimate is carried forward by
// odometry. Until the filter is confident the robot wanders towards open space (what it sees,
// not the map), which is what the filter needs: views from several places.
//
// Arrival: the estimate's cell within goal_radius_cells of the goal while the filter is
// confident, which also means no second cluster holds more than confident_second_mass (the same
// honesty rule as the discrete mode: no arrival while two places explain the data), on a step
// whose scan was measured and fits within lost_fit_nats of the long-term fit, and only when no
// other place fits the recent scans better by its margin (ParticleFilter::check_rivals).

#include <cstdint>
#include <span>
#include <vector>

#include "daemon/navigator.hpp"
#include "daemon/planning/astar.hpp"
#include "daemon/planning/path_tracker.hpp"
#include "estimators/coarse_map.hpp"
#include "estimators/particle_filter.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"

namespace cmn {

struct ContinuousNavigatorParams {
  ParticleFilterParams filter;
  PathTrackerParams tracker;
  double update_min_d_m = 0.05;    // AMCL's update_min_d (0.25 m there; coarse cells are small)
  double update_min_a_rad = 0.1;   // AMCL's update_min_a (0.2 rad there)
  int goal_radius_cells = 0;       // arrival: the estimate's cell this close (Chebyshev) to the goal
  double explore_linear_mps = 0.2;
  double explore_angular_radps = 0.8;
  double explore_clearance_m = 0.45;  // a return nearer than this ahead: turn in place
  double front_half_angle_rad = 0.5;  // "ahead": the beams within this of straight on
  // Stuck: this many steps in a row commanding forward while odometry moved less than 1 cm per
  // step (the obstacle stop holds the robot: the world is narrower than the coarse cell says).
  // Then the next cell of the path counts as blocked for blocked_memory_steps, the plan goes
  // round it, and the robot turns away for turn_away_steps.
  int stuck_steps = 10;
  int blocked_memory_steps = 300;
  int turn_away_steps = 5;
  // Held: this many steps in a row tracking a path while the robot's net displacement stayed
  // under 5 cm, turning on the spot included (the tracker turning to a path it cannot take). Held
  // within held_goal_cells of the goal cell, facing it, with returns in its way (ahead, within
  // robot_radius_m either side) nearer than the goal cell's centre, is arrival: it cannot get
  // closer (the discrete mode's arrive_when_goal_blocked). On aws_small_house (cmn-sim --seed 19)
  // the end of a thin wall beside the goal cell held the robot 0.48 cells short of it, its
  // estimate 0.74, turning for 2,000 steps.
  int held_steps = 25;
  double held_goal_cells = 1.0;
  double robot_radius_m = 0.18;  // with_scale_of takes NavigatorParams::robot_radius_m

  // Throws std::invalid_argument naming the first bad field (also the filter's and tracker's).
  void validate() const;
};

// Defaults with the particle filter's scale prior taken from the discrete navigator's settings:
// the scale range it searches (with_unknown_scale), or its one known cell size (scaled_to_cell).
ContinuousNavigatorParams with_scale_of(const NavigatorParams& navigation);

enum class ContinuousMode : std::uint8_t { kLocalizing, kNavigating, kArrived, kNoPath };
const char* continuous_mode_name(ContinuousMode m);

struct ContinuousDecision {
  ContinuousMode mode = ContinuousMode::kLocalizing;
  double linear_mps = 0.0;
  double angular_radps = 0.0;
  ParticleEstimate estimate;       // as of the last filter update
  TrackerPose pose;                // the estimate carried to now by odometry, map metres
  CellIndex cell;                  // the coarse cell of `pose`
  double scale_m_per_cell = 0.0;
  bool filter_updated = false;     // this step measured
  bool ambiguous = false;          // tight, but a rival cluster holds mass: no arrival
  bool stuck = false;              // this step found the robot stuck and blocked a cell
  bool held = false;               // no net progress for held_steps while tracking
  std::size_t particles = 0;
  double clearance_m = 0.0;        // nearest return ahead
  // The last filter update's scan evidence (MeasureResult::log_mean_likelihood) and the uniform
  // particles its resample injected: what a trace needs to see a kidnapping recovered.
  double log_evidence = 0.0;
  std::size_t injected = 0;
  RivalCheck rival;  // checked: this step would have arrived and checked for rivals first
};

class ContinuousNavigator {
 public:
  // Throws std::invalid_argument on bad params or a goal that is not a free cell.
  ContinuousNavigator(const CoarseMap& map, const ContinuousNavigatorParams& params, CellIndex goal,
                      std::uint64_t seed);

  // `odometry` is the base's pose in its odometry frame (metres), `scan` taken there.
  ContinuousDecision step(const Pose2& odometry, const Scan& scan);
  // Forget the pose: particles uniform again (cmnctl relocalize, or after being carried).
  void relocalize();
  // A new goal; the belief is kept. Throws std::invalid_argument when it is not a free cell.
  void set_goal(CellIndex goal);

  const ParticleFilter& filter() const { return filter_; }
  // The filter's measurement on `pool` (ParticleFilter::set_parallel; nullptr: this thread).
  void set_parallel(ParallelFor* pool) { filter_.set_parallel(pool); }
  std::span<const PathPoint> path() const { return path_m_; }
  const std::vector<CellIndex>& path_cells() const { return path_cells_; }
  CellIndex goal() const { return goal_; }

 private:
  void update_filter(const Pose2& odometry, const Scan& scan, ContinuousDecision& d);
  void carry_estimate(const Pose2& odometry, ContinuousDecision& d) const;
  void explore(const Scan& scan, ContinuousDecision& d);
  bool plan_from(CellIndex from, double scale);
  void turn_away(const Scan& scan, ContinuousDecision& d) const;
  bool near_goal_facing_it(const ContinuousDecision& d, double within_cells) const;
  bool goal_blocked_ahead(const ContinuousDecision& d, const Scan& scan) const;
  void note_progress(const Pose2& odometry, const Scan& scan, ContinuousDecision& d);
  bool rivals_clear(ContinuousDecision& d);

  CoarseMap map_;
  ContinuousNavigatorParams params_;
  CellIndex goal_;
  ParticleFilter filter_;
  AStar astar_;
  std::vector<CellIndex> path_cells_;
  std::vector<PathPoint> path_m_;
  bool started_ = false;
  Pose2 last_update_odom_;
  ParticleEstimate estimate_;
  double log_evidence_ = 0.0;
  std::size_t injected_ = 0;
  // Stuck detection and the cells it blocked (expiring at step_ + blocked_memory_steps).
  int step_ = 0;
  Pose2 last_odom_;
  bool commanded_forward_ = false;
  bool planned_ = false;  // the last step tracked path_cells_
  int stuck_count_ = 0;
  Pose2 held_anchor_;  // where the robot stood when held_count_ started
  int held_count_ = 0;
  int turning_away_ = 0;
  int explore_turn_ = 0;  // turning in place while exploring: +1 left, -1 right, 0 not
  struct Blocked {
    CellIndex cell;
    int until_step;
  };
  std::vector<Blocked> blocked_;
};

}  // namespace cmn
