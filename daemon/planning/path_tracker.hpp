#pragma once
// Path tracking for continuous CMN (seed §3.3.2, issue 12): a path in metres and the pose
// estimate in, a twist out. Two laws:
//  - kThesis: the thesis's controller. Leading path points within 0.15 m are dropped (the thesis
//    code's rule); the lookahead point is then the last path point closer than r,
//    r starting at 0.2 m and growing by 25% up to 2 m until one is found; beta is the bearing to
//    it, omega = k_p beta, v = k_f (1 - |beta / pi|)^k_e + k_a, clamped to [0, max_linear].
//  - kRegulatedPurePursuit: Nav2's RPP (Macenski et al. 2023, research/navigation_anchors.md
//    §2.1): the carrot at the lookahead distance along the path (fixed, or speed x time clamped),
//    curvature 2 y / L^2, speed regulated down on tight curvature, near obstacles and on the
//    approach to the goal, and a rotation in place when the carrot is more than 45 degrees off.
//
// Frame: the map frame in metres, x east, y north, yaw counter-clockwise from east. Pure code:
// no state between calls, no allocation.

#include <cstdint>
#include <span>

namespace cmn {

struct PathPoint {
  double x_m = 0.0;
  double y_m = 0.0;
};

enum class TrackerKind : std::uint8_t { kThesis, kRegulatedPurePursuit };
const char* tracker_kind_name(TrackerKind k);

struct PathTrackerParams {
  TrackerKind kind = TrackerKind::kRegulatedPurePursuit;
  double max_linear_mps = 0.3;
  double max_angular_radps = 1.5;

  // kThesis (seed §3.3.2; the thesis code clamps v to 0.3 m/s, research/thesis_code_study.md).
  double thesis_min_lookahead_m = 0.2;
  double thesis_max_lookahead_m = 2.0;
  double thesis_lookahead_growth = 1.25;
  double thesis_drop_within_m = 0.15;  // leading path points this close are dropped (thesis code)
  double k_p = 0.9;
  double k_f = 1.0;
  double k_e = 5.0;
  double k_a = 0.0;

  // kRegulatedPurePursuit (Nav2 defaults where they fit a small robot).
  double lookahead_m = 0.6;
  bool velocity_scaled_lookahead = false;
  double lookahead_time_s = 1.5;
  double min_lookahead_m = 0.3;
  double max_lookahead_m = 0.9;
  double rotate_to_heading_min_angle_rad = 0.785;
  double rotate_to_heading_radps = 1.0;
  double regulated_min_radius_m = 0.9;  // curvature regulation below this turning radius
  double regulated_min_speed_mps = 0.1;
  double obstacle_scaling_dist_m = 0.6;  // proximity regulation inside this clearance
  double approach_scaling_dist_m = 0.6;  // slow down within this path length of the end
  double min_approach_linear_mps = 0.05;

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct TrackerPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct TrackerOutput {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
  PathPoint lookahead;            // the point steered at
  double lookahead_m = 0.0;       // its distance from the robot
  bool rotating_to_heading = false;
  double remaining_m = 0.0;       // path length from the closest point to the end
};

// An empty path, or any non-finite input, gives a zero twist. `speed_mps` is the robot's current
// forward speed (velocity-scaled lookahead); `clearance_m` the distance to the nearest obstacle
// the sensors see (proximity regulation; infinity when none).
TrackerOutput track_path(std::span<const PathPoint> path, const TrackerPose& pose,
                         const PathTrackerParams& params, double speed_mps = 0.0,
                         double clearance_m = 1e300);

}  // namespace cmn
