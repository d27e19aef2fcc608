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

enum class HalKind : std::uint8_t { kSim, kDevices };
const char* hal_kind_name(HalKind k);  // "sim", "devices": the config's spelling

struct SimHalConfig {
  std::filesystem::path world;  // ROS map_server YAML; resolved against the config's folder
  double time_scale = 1.0;      // simulated seconds per wall-clock second
  std::uint64_t seed = 1;
  std::optional<Pose2> start;   // absent: a random free pose drawn from the seed
  // Where the coarse map lies on the world (*.reg.yaml, docs/DESIGN.md §6.2); empty: none. Only
  // for reporting the robot's true cell in `metrics`, never read by the navigation.
  std::filesystem::path registration;
  SimParams params;             // params.robot_radius_m comes from RobotConfig
  // A D435-like depth camera on the simulated robot (hal/sim SimDepth), level, facing forward,
  // decimated to 212 x 120, at camera_height_m; the LiDAR-hidden obstacles are table tops to it.
  bool depth_camera = false;
  bool color_camera = false;    // the same camera's colour stream (SimColor), for perception.mode rgb
  double camera_height_m = 0.6;
};

// The real drivers (hal.kind devices, docs/hardware.md). Ports and sockets are resolved against
// the config's folder when relative (an emulated robot's ptys live beside the build).
struct KobukiConfig {
  std::string port = "/dev/kobuki";
  double ticks_per_m = 11724.41658;  // kobuki_core: 2578.33 ticks per wheel turn, 35 mm wheels
  double wheel_base_m = 0.230;
  bool gyro_heading = true;          // heading from the gyro, as the reference driver does
  double max_linear_mps = 0.7;
  double max_angular_radps = 3.1416;
  double timeout_s = 0.1;            // silence after which the base is stale (the robot streams at 50 Hz)
};

struct RplidarConfig {
  std::string port = "/dev/rplidar";
  int baud = 0;                      // 0: ask the device at 115200, 256000 and 1000000
  std::string scan_mode = "auto";    // auto | standard | express
  double mount_yaw_rad = 0.0;        // the device's 0 degrees, counter-clockwise from the robot's forward
  double mount_x_m = 0.0;
  double mount_y_m = 0.0;
  float range_min_m = 0.15f;
  float range_max_m = 12.0f;
  int motor_pwm = 660;
  double timeout_s = 0.5;
};

struct OdriveCanConfig {
  std::string interface = "can0";    // a SocketCAN interface, or unix:PATH (an emulator's socket)
  int left_node = 0;
  int right_node = 1;
  double wheel_radius_m = 0.08;
  double track_width_m = 0.4;
  bool right_mirrored = true;
  double max_linear_mps = 1.0;
  double max_angular_radps = 3.0;
  double timeout_s = 0.3;
  double watchdog_timeout_s = 0.5;
  std::string firmware = "0.5";      // 0.5 | 0.6: the CAN Simple dialect (heartbeat layout, watchdog)
  // FW 0.5 has no CAN message for the axis watchdog: it is set with odrivetool, and the driver
  // refuses to drive until the config says so. FW 0.6: written over CAN (RxSdo) to these endpoints.
  bool watchdog_set_over_usb = false;
  int endpoint_enable_watchdog = 0;
  int endpoint_watchdog_timeout = 0;
};

struct RealsenseConfig {
  bool enabled = false;
  bool color = false;                // also stream its colour camera (perception.mode rgb)
  std::string serial;                // empty: the only RealSense attached
  int width_px = 848;
  int height_px = 480;
  int fps = 30;
  double depth_units_m = 0.001;
  double fx = 421.0, fy = 421.0, ppx = 424.0, ppy = 240.0;  // a D435's 848x480 depth, roughly
  double mount_x_m = 0.1, mount_y_m = 0.0, mount_z_m = 0.5;
  double mount_roll_rad = 0.0, mount_pitch_rad = 0.0, mount_yaw_rad = 0.0;
  int decimation = 4;
  double min_depth_m = 0.2;
  double max_depth_m = 4.0;
  double timeout_s = 1.0;
};

// What `cmn-hw emulate --config` builds behind the ports above: the simulator's world, with the
// base and the LiDAR emulated byte for byte (hal/emulators/). cmnd never reads it.
struct EmulatorConfig {
  std::filesystem::path world;       // ROS map_server YAML; resolved against the config's folder
  std::uint64_t seed = 1;
  std::optional<Pose2> start;        // absent: a random free pose drawn from the seed
  std::string rplidar_model = "a2m8";  // a1 | a2m8 | a3 | s1
  // Where the coarse map lies on the world (*.reg.yaml): `pose` on the emulator's stdin then also
  // says the robot's true cell. Empty: none.
  std::filesystem::path registration;
};

struct HalConfig {
  HalKind kind = HalKind::kSim;
  std::string base = "kobuki";       // hal.kind devices: kobuki | odrive_can
  bool usb_hotplug = true;           // watch USB hot-plug (libusb) to notice an unplug at once
  KobukiConfig kobuki;
  RplidarConfig rplidar;
  OdriveCanConfig odrive_can;
  RealsenseConfig realsense;
  EmulatorConfig emulator;
  // The base's deadman (hal/devices.hpp): it stops when no twist arrives for this long.
  double twist_timeout_s = hal::kDefaultTwistTimeoutS;
  SimHalConfig sim;
};

struct MapConfig {
  std::filesystem::path coarse;  // .cmap / image; resolved against the config's folder
  // The coarse map's cell size, if anyone knows it roughly: with scale "estimate" the centre of the
  // scale prior (it may be off by hint_spread either way); with scale "known" the exact cell size,
  // one filter at that scale (scaled_to_cell in daemon/navigator.hpp).
  std::optional<double> cell_size_hint_m;
  // "estimate" (the default): the robot estimates the map's metres per cell while it localizes
  // (estimators/scale_bank.hpp); "known": the hint is the truth.
  std::string scale = "estimate";
  double scale_hint_spread = 2.0;      // with a hint: the scale is searched in [hint / this, hint x this]
  double scale_min_m_per_cell = 0.2;   // without a hint: the range searched
  double scale_max_m_per_cell = 1.0;
  bool scale_per_axis = false;         // separate scales along the map's columns and rows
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

// Which CMN loop the worker runs (navigation.mode) and the continuous one's settings.
struct ContinuousConfig {
  std::string mode = "discrete";    // discrete: stop, measure, one action; continuous: particles and twists
  double period_s = 0.2;            // one iteration: a measurement and a timed twist
  std::string tracker = "rpp";      // rpp (regulated pure pursuit) or thesis
  std::string measurement = "field";  // field (likelihood field) or patch (the thesis's MSE)
  int max_particles = 100000;       // the start's count, and the most KLD sampling keeps
  int min_particles = 500;
  double max_linear_mps = 0.3;      // the path tracker's cruise speed
  double update_min_d_m = 0.05;     // the filter updates after this much travel...
  double update_min_a_rad = 0.1;    // ...or this much turn
  int filter_threads = 1;           // the particle filter's measurement, the worker's thread included
  int rival_window_scans = 8;       // scans checked for a rival place before an arrival; 0: no check
};

// What the discrete navigator measures (issue 13): the LiDAR's scan, a four-pivot depth panorama,
// or both; and how a depth frame becomes occupancy.
struct PerceptionConfig {
  std::string mode = "lidar";      // lidar | depth | fused | rgb
  std::filesystem::path rgb_model;  // rgb: the ONNX network (estimators/rgb/ contract)
  bool corner_fill = true;         // depth alone: the thesis's corner fill
  double min_height_m = 0.08;      // the obstacle band over the floor
  double max_height_m = 1.2;
  double max_depth_m = 3.0;        // depths trusted
  double frame_timeout_s = 1.0;    // a view waits this long for a frame taken after the pivot
  double obstacle_memory_s = 30.0;  // the views' obstacles stay in the obstacle stop this long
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
  ContinuousConfig continuous;
  PerceptionConfig perception;
  StatusConfig status;
  SupervisorConfig supervisor;
};

}  // namespace cmn
