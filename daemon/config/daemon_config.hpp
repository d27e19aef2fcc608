#pragma once
// Everything cmnd is configured with, typed, after loading and validation (daemon/config/
// load_config.hpp). Each field's key, unit, range and description is declared once, in
// daemon/config/schema.cpp; the defaults are the ones written here and in the parameter structs
// of the code (NavigatorParams, SimParams), so the schema never restates a default.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>

#include "daemon/navigator.hpp"
#include "estimators/pose.hpp"
#include "hal/deadman.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn {

enum class HalKind : std::uint8_t { kSim, kKobuki, kOdriveCan };
const char* hal_kind_name(HalKind k);  // "sim", "kobuki", "odrive_can": the config's spelling

struct SimHalConfig {
  std::filesystem::path world;  // ROS map_server YAML; resolved against the config's folder
  double time_scale = 1.0;      // simulated seconds per wall-clock second
  std::uint64_t seed = 1;
  std::optional<Pose2> start;   // absent: a random free pose drawn from the seed
  // Where the coarse map lies on the world (*.reg.yaml, docs/DESIGN.md §6.2); empty: none. Only
  // for reporting the robot's true cell in `metrics`, never read by the navigation.
  std::filesystem::path registration;
  SimParams params;             // params.robot_radius_m comes from RobotConfig
};

struct HalConfig {
  HalKind kind = HalKind::kSim;
  // The base's deadman (hal/devices.hpp): it stops when no twist arrives for this long.
  double twist_timeout_s = hal::kDefaultTwistTimeoutS;
  SimHalConfig sim;
};

struct MapConfig {
  std::filesystem::path coarse;  // .cmap / image; resolved against the config's folder
  // The coarse map's cell size when known: the local grid spans the filter's patch of cells of
  // this size and one forward action drives one cell (scaled_to_cell in daemon/navigator.hpp).
  std::optional<double> cell_size_hint_m;
};

struct RobotConfig {
  double radius_m = NavigatorParams{}.robot_radius_m;  // the footprint, for clearance and the sim
};

// The motion controllers' limits. The thesis's constraints (research/thesis_code_study.md §2b):
// 0.05-0.3 m/s, 0.2-1 rad/s, a discrete motion is done within 0.01 m / 0.5 degrees.
struct ControlConfig {
  double rate_hz = 100.0;
  double min_linear_mps = 0.05;
  double max_linear_mps = 0.3;
  double min_angular_radps = 0.2;
  double max_angular_radps = 1.0;
  double pivot_tolerance_rad = 0.5 * std::numbers::pi / 180.0;
  double forward_tolerance_m = 0.01;
  // Not in the thesis (its first-order filter made acceleration depend on the loop rate): gentle
  // enough for a Kobuki carrying a laptop, reached in well under one 0.43 m step.
  double max_linear_accel_mps2 = 0.5;
  double max_angular_accel_radps2 = 2.0;
};

struct SafetyConfig {
  // The control loop's obstacle stop (rt/obstacle_stop.hpp): a footprint corridor of
  // robot.radius_m + footprint_margin_m to each side, reaching the stopping distance at the
  // current speed (braking at control.max_linear_accel_mps2, plus stop_latency_s and the scan's
  // age) ahead of the footprint; any valid return inside it stops the robot.
  double footprint_margin_m = 0.03;
  double stop_latency_s = 0.05;
  double max_scan_age_s = 0.3;  // an older scan counts as no scan: no linear motion
  // A scan that is blind in the direction of travel forbids the move (estimators/scan_coverage.hpp):
  // within +-sector_half_angle of it, at least min_valid_returns valid returns and returns in at
  // least min_covered_fraction of its 10-degree bins.
  double sector_half_angle_rad = ScanCoverageParams{}.half_angle_rad;
  int min_valid_returns = ScanCoverageParams{}.min_valid_returns;
  double min_covered_fraction = ScanCoverageParams{}.min_covered_fraction;
};

// The coverage rule both the obstacle stop and the navigator apply: 10-degree bins over the sector.
inline ScanCoverageParams scan_coverage(const SafetyConfig& s) {
  ScanCoverageParams p;
  p.half_angle_rad = s.sector_half_angle_rad;
  p.bins = std::max(1, static_cast<int>(std::lround(2.0 * s.sector_half_angle_rad / (std::numbers::pi / 18.0))));
  p.min_valid_returns = s.min_valid_returns;
  p.min_covered_fraction = s.min_covered_fraction;
  return p;
}

struct StatusConfig {
  std::string socket = "/run/cmnd/cmnd.sock";
  std::string group = "cmn";  // peers outside it may only read (docs/DESIGN.md §6.4)
};

struct SupervisorConfig {
  double rate_hz = 5.0;
  // A worker heartbeat that stands still this long halts the robot and withholds the watchdog.
  double worker_timeout_s = 5.0;
};

struct DaemonConfig {
  std::filesystem::path source;  // the file it was loaded from
  HalConfig hal;
  MapConfig map;
  RobotConfig robot;
  ControlConfig control;
  SafetyConfig safety;
  // What the navigator is built with, final: the local grid spans filter.patch_cells cells of
  // assumed_cell_m, the scale hint and the robot radius already applied.
  NavigatorParams navigation;
  StatusConfig status;
  SupervisorConfig supervisor;
};

}  // namespace cmn
