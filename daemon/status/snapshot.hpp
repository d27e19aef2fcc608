#pragma once
// What the worker publishes for the status server: a plain value type, filled by the worker once
// per iteration and handed over through a latest-value slot; the status thread copies it out and
// renders it (JSON for `status`, a PNG for `snapshot`). Nothing here is read on the control thread.
//
// Conventions (docs/DESIGN.md §5): cells are (row, col), row 0 at the top; headings E N W S.

#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "estimators/coarse_map.hpp"

namespace cmn::status {

// What the daemon is doing. kIdle: no goal yet; kPaused: held by `pause` (resumes where it was);
// kStopped: latched e-stop from `stop` or a fault, cleared only by `resume`.
// kAmbiguous: the robot explores on because two places explain what it sees about equally
// (Decision::ambiguous); it never declares arrival meanwhile.
enum class Mode : std::uint8_t { kIdle, kExploring, kPlanning, kArrived, kUnreachable, kPaused, kStopped, kAmbiguous };
const char* mode_name(Mode m);  // "idle", "exploring", ...: the strings of the JSON

// A pose on the coarse map with the filter's mass at it.
struct CellPose {
  CellIndex cell;
  Heading heading = Heading::kEast;
  friend bool operator==(const CellPose&, const CellPose&) = default;
};

struct RankedHypothesis {
  CellPose pose;
  double mass = 0.0;  // the filter's probability of this (cell, heading), in [0, 1]
};

// The last command the worker sent to the control loop and what came of it.
struct CommandRecord {
  std::string name;    // "forward", "pivot_left", "pivot_right", "twist", ... ; empty before the first
  std::string result;  // "pending" while it runs, then "completed", "blocked", "timeout", "aborted"
};

struct ControllerState {
  std::string active;          // controller running now: "pivot", "forward", "twist" or "none"
  std::string target;          // what it drives to, for people: "yaw N", "1 cell", "0.20 m/s 1.5 s"
  double remaining = 0.0;      // how much is left of target, in remaining_unit
  std::string remaining_unit;  // "rad", "m" or "s"; empty when active is "none"
};

struct ObstacleState {
  // The control loop's obstacle stop for moving forward now (rt/obstacle_stop.hpp): clear,
  // obstacle, scan_stale, no_scan or scan_invalid.
  std::string verdict = "no_scan";
  double nearest_m = std::numeric_limits<double>::infinity();  // nearest return in the corridor's width
  double reach_m = 0.0;       // how far ahead the footprint corridor reaches at the current speed
  bool blocked = false;       // the reactive stop holds forward motion now
  double scan_age_s = 0.0;    // age of the scan the decision used
};

struct FaultState {
  bool latched = false;             // motion is forbidden until `resume` clears it
  std::vector<std::string> active;  // one line per fault, oldest first
};

// Control-loop timing as rt's loop statistics report it.
struct LoopTiming {
  std::uint64_t iterations = 0;
  std::uint64_t overruns = 0;  // periods whose work ended after the next deadline
  std::uint64_t skipped = 0;   // deadlines dropped to catch up (never burst)
  double wake_latency_p50_us = 0.0;
  double wake_latency_p99_us = 0.0;
  double wake_latency_max_us = 0.0;
  double period_s = 0.0;
  // Last so positional initializers written before it still mean what they said.
  double wake_latency_p999_us = 0.0;
};

struct StatusSnapshot {
  Mode mode = Mode::kIdle;
  CellPose estimate;                         // the filter's best state
  double confidence = 0.0;                   // its mass, in [0, 1]
  std::vector<RankedHypothesis> hypotheses;  // up to kMaxHypotheses, most probable first
  double entropy_nats = 0.0;                 // of the whole belief
  std::optional<CellIndex> goal;             // none before the first `goal`
  std::vector<CellIndex> path;               // planned cells from the estimate to the goal; may be empty
  CommandRecord last_command;
  ControllerState controller;
  ObstacleState obstacle;
  std::map<std::string, std::string> devices;  // device name -> "ok", "stale", "absent", "fault: ..."
  FaultState faults;
  LoopTiming loop;
  std::uint64_t iteration = 0;  // CMN iterations (measure, update, command) completed
  // The map's scale as the robot believes it: metres per cell along the columns (x) and rows (y),
  // and the spread (weighted standard deviation of log scale); `estimated` false when the scale
  // is known (map.scale known), the spread then 0.
  struct Scale {
    double x_m_per_cell = 0.0, y_m_per_cell = 0.0;
    double x_log_spread = 0.0, y_log_spread = 0.0;
    bool estimated = false;
    int layers = 0, active_layers = 0;
  } scale;

  // navigation.mode continuous: the particle filter's pose estimate on the map in cells (x along
  // the columns, y down the rows, yaw counter-clockwise from east), its covariance (cells^2),
  // yaw spread, the particle count and the mass of the strongest rival cluster. Absent in the
  // discrete mode.
  struct ContinuousPose {
    double x_cells = 0.0, y_cells = 0.0, yaw_rad = 0.0;
    double cov_xx = 0.0, cov_xy = 0.0, cov_yy = 0.0, yaw_std_rad = 0.0;
    std::size_t particles = 0;
    double rival_mass = 0.0;
  };
  std::optional<ContinuousPose> pose;

  // What the discrete navigator measures with (perception.mode, issue 13): the configured mode,
  // what the last measurement used ("lidar", "depth", "fused") and, when that is the LiDAR alone
  // for want of the camera, why ("sim depth camera: no frame within 1 s of the pivot").
  struct Perception {
    std::string mode = "lidar";
    std::string using_now = "lidar";
    std::string note;
    int views = 0;  // depth or colour views in the last measurement (4: a full panorama)
    // Of the last measured local grid's known pixels, the share occupied (< 0.5); -1 before one.
    double occupied_share = -1.0;
    // Worker seconds spent reducing the last step's depth views to rays (in a panorama, all but
    // the forward view's while the robot pivoted); 0 for the LiDAR and RGB.
    double processing_s = 0.0;
  } perception;

  // For the snapshot PNG and `status` with belief. The map is immutable for the daemon's life, so
  // it is shared, not copied with each snapshot; null before the daemon has one.
  std::shared_ptr<const CoarseMap> map;
  // One rows*cols row-major layer per heading layer, in layer order E, N, W, S (one layer when the
  // heading is known). Empty when the worker has no belief yet.
  std::vector<std::vector<double>> belief;

  static constexpr std::size_t kMaxHypotheses = 5;
};

// The `status` reply body. The map cells and the belief are large, so they are included only
// with include_belief: "map": {"rows", "cols", "cells": ["..#", ...]} ('.' free, '#' occupied,
// '?' unknown) and "belief": [[layer 0 ...], ...]. Without it "map" holds rows and cols only.
// Non-finite numbers become null (JSON has no NaN).
nlohmann::json to_json(const StatusSnapshot& s, bool include_belief);

}  // namespace cmn::status
