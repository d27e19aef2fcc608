#pragma once
// Everything cmnd is configured with, typed, after loading and validation (daemon/config/
// load_config.hpp). Each field's key, unit, range and description is declared once, in
// daemon/config/schema.cpp; the defaults are the ones written here and in the parameter structs
// of the code (NavigatorParams, SimParams), so the schema never restates a default.

#include <cstdint>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>

#include "daemon/navigator.hpp"
#include "estimators/pose.hpp"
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
  // The reactive stop: forward motion is refused while more than this fraction of the
  // front-centre block of the local occupancy is occupied (the thesis's wall-ahead rule).
  double obstacle_fraction = 0.25;
  double max_scan_age_s = 0.5;  // an older scan counts as no scan: no forward motion
};

struct StatusConfig {
  std::string socket = "/run/cmnd/cmnd.sock";
  std::string group = "cmn";  // peers outside it may only read (docs/DESIGN.md §6.4)
};

struct SupervisorConfig {
  double rate_hz = 5.0;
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
