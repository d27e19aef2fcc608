#pragma once
// What the depth camera saw in the way, remembered in the odometry frame (issue 13): the one rule
// by which cmnd's worker and cmn-sim's lockstep robot feed the camera to the obstacle stop.
//
// Why a memory at all: a level camera at height h sees an obstacle top at height H only from
// (H - h) / tan(29 deg) away (a D435's half vertical field), 0.72 m for a 0.7 m table top under a
// camera at 0.3 m; nearer, the top is above the image and the camera sees under it. So what stops
// the robot at a table is what the camera saw from further off. The points stay where they were
// seen while the robot moves and turns.
//
// Why only time and distance forget a point, never a view that looks past it: the camera looks
// under a near table top, so a view that sees the wall behind says nothing about the top. And
// age alone does not forget what is near the robot (keep_near_m): the camera cannot see it again
// from there, and a robot standing at a table for longer than memory_s must still not drive into
// it. A moving person is the LiDAR's to see; a point it leaves behind blocks a path until it has
// aged and the robot has moved away from it.
//
// Points are kept one per cell_m square (the newest sighting), so a table seen again and again
// stays a few dozen points. Value type; one thread at a time.

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "estimators/scan.hpp"
#include "rt/controllers/forward.hpp"

namespace cmn {

struct ObstacleMemoryParams {
  double memory_s = 30.0;   // [0, 600]: a point is forgotten this long after it was last seen (0: none kept)
  double radius_m = 2.5;    // > 0: ...or once the robot is further from it than this
  double keep_near_m = 1.0; // [0, radius_m]: but not by age while the robot is this near it
  double cell_m = 0.05;     // > 0: one point per square of this side
  std::size_t capacity = 1024;  // > 0: at most this many, the newest sightings first

  // Throws std::invalid_argument naming the field and the reason.
  void validate() const;
};

struct RememberedObstacle {
  double x_m = 0.0, y_m = 0.0;  // odometry frame
  double seen_s = 0.0;          // the caller's clock when it was last seen
};

class ObstacleMemory {
 public:
  explicit ObstacleMemory(const ObstacleMemoryParams& params);  // validates

  // `returns` (angle, range from the robot's centre; append_depth_obstacles' kind) were seen from
  // `at` (odometry frame) at `now_s`. Non-finite or non-positive ranges are skipped.
  void add(const Scan& returns, const rt::PlanarPose& at, double now_s);
  // Drops what lies further than radius_m from `robot`, and what was seen more than memory_s
  // before `now_s` unless it lies within keep_near_m; then keeps the newest `capacity` sightings.
  void forget(const rt::PlanarPose& robot, double now_s);
  // The points, newest sighting first (ties by position, so the order is the same every run).
  const std::vector<RememberedObstacle>& points() const { return points_; }
  std::size_t size() const { return points_.size(); }
  const ObstacleMemoryParams& params() const { return params_; }

 private:
  void rebuild();

  ObstacleMemoryParams params_;
  std::unordered_map<std::uint64_t, RememberedObstacle> cells_;  // key: the point's cell
  std::vector<RememberedObstacle> points_;
};

}  // namespace cmn
