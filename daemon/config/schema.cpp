#include "daemon/config/schema.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "daemon/config/overloaded.hpp"
#include "hal/deadman.hpp"
#include "hal/types.hpp"

namespace cmn {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

constexpr ValueRange closed(double lo, double hi) { return {lo, hi, false, false}; }
constexpr ValueRange open_closed(double lo, double hi) { return {lo, hi, true, false}; }
constexpr ValueRange closed_open(double lo, double hi) { return {lo, hi, false, true}; }
constexpr ValueRange open(double lo, double hi) { return {lo, hi, true, true}; }

using C = DaemonConfig;

// One row per key, in the order docs/config.md lists them. The lambda names the field; its
// return type is the key's type.
const KeySpec kSchema[] = {
    // hal
    {"hal.kind", [](C& c) -> auto& { return c.hal.kind; }, "", {},
     "which HAL drives the robot: sim (the built-in simulator) or devices (the drivers below)"},
    {"hal.twist_timeout_s", [](C& c) -> auto& { return c.hal.twist_timeout_s; }, "s",
     closed(hal::kMinTwistTimeoutS, hal::kMaxTwistTimeoutS),
     "deadman: the base stops when no twist arrives for this long (at least two control periods)"},
    {"hal.base", [](C& c) -> auto& { return c.hal.base; }, "", {},
     "hal.kind devices: which base drives the wheels, kobuki or odrive_can"},
    {"hal.usb_hotplug", [](C& c) -> auto& { return c.hal.usb_hotplug; }, "", {},
     "watch USB hot-plug so an unplugged device stops the robot at once (else its time-out does)"},
    {"hal.kobuki.port", [](C& c) -> auto& { return c.hal.kobuki.port; }, "", {},
     "the Kobuki's serial port (the udev rule in systemd/udev makes /dev/kobuki)"},
    {"hal.kobuki.ticks_per_m", [](C& c) -> auto& { return c.hal.kobuki.ticks_per_m; }, "1/m", open_closed(0, 1e6),
     "encoder ticks per metre of wheel travel"},
    {"hal.kobuki.wheel_base_m", [](C& c) -> auto& { return c.hal.kobuki.wheel_base_m; }, "m", open_closed(0, 2),
     "distance between the wheels"},
    {"hal.kobuki.gyro_heading", [](C& c) -> auto& { return c.hal.kobuki.gyro_heading; }, "", {},
     "take the heading from the gyro instead of the encoders"},
    {"hal.kobuki.max_linear_mps", [](C& c) -> auto& { return c.hal.kobuki.max_linear_mps; }, "m/s", open_closed(0, 0.7),
     "the driver clamps every twist to this speed"},
    {"hal.kobuki.max_angular_radps", [](C& c) -> auto& { return c.hal.kobuki.max_angular_radps; }, "rad/s",
     open_closed(0, 3.1416), "the driver clamps every twist to this turn rate"},
    {"hal.kobuki.timeout_s", [](C& c) -> auto& { return c.hal.kobuki.timeout_s; }, "s", closed(0.04, 2),
     "no packet for this long: the base is stale and the robot stops"},
    {"hal.rplidar.port", [](C& c) -> auto& { return c.hal.rplidar.port; }, "", {},
     "the RPLIDAR's serial port (the udev rule in systemd/udev makes /dev/rplidar)"},
    {"hal.rplidar.baud", [](C& c) -> auto& { return c.hal.rplidar.baud; }, "", closed(0, 1000000),
     "115200 (A1, A2M8), 256000 (A2M12, A3, S1), 1000000 (S2); 0 asks the device at each"},
    {"hal.rplidar.scan_mode", [](C& c) -> auto& { return c.hal.rplidar.scan_mode; }, "", {},
     "auto (express where the model has it), standard or express"},
    {"hal.rplidar.mount_yaw_deg", [](C& c) -> auto& { return c.hal.rplidar.mount_yaw_rad; }, "deg",
     closed(-360, 360), "where the device's 0 degrees points, counter-clockwise from the robot's forward",
     kDegToRad},
    {"hal.rplidar.mount_x_m", [](C& c) -> auto& { return c.hal.rplidar.mount_x_m; }, "m", closed(-1, 1),
     "the device's position ahead of the robot's centre"},
    {"hal.rplidar.mount_y_m", [](C& c) -> auto& { return c.hal.rplidar.mount_y_m; }, "m", closed(-1, 1),
     "the device's position left of the robot's centre"},
    {"hal.rplidar.range_min_m", [](C& c) -> auto& { return c.hal.rplidar.range_min_m; }, "m", closed(0, 1),
     "shorter returns are dropped"},
    {"hal.rplidar.range_max_m", [](C& c) -> auto& { return c.hal.rplidar.range_max_m; }, "m", open_closed(0, 40),
     "longer returns are dropped"},
    {"hal.rplidar.motor_pwm", [](C& c) -> auto& { return c.hal.rplidar.motor_pwm; }, "", closed(0, 1023),
     "A2/A3 motor speed (Slamtec's default 660)"},
    {"hal.rplidar.timeout_s", [](C& c) -> auto& { return c.hal.rplidar.timeout_s; }, "s", closed(0.1, 5),
     "no revolution for this long: the LiDAR is stale and the robot stops"},
    {"hal.odrive_can.interface", [](C& c) -> auto& { return c.hal.odrive_can.interface; }, "", {},
     "SocketCAN interface (can0), or unix:PATH for an emulator's socket"},
    {"hal.odrive_can.left_node", [](C& c) -> auto& { return c.hal.odrive_can.left_node; }, "", closed(0, 63),
     "CAN node id of the left wheel's axis"},
    {"hal.odrive_can.right_node", [](C& c) -> auto& { return c.hal.odrive_can.right_node; }, "", closed(0, 63),
     "CAN node id of the right wheel's axis"},
    {"hal.odrive_can.wheel_radius_m", [](C& c) -> auto& { return c.hal.odrive_can.wheel_radius_m; }, "m",
     open_closed(0, 1), "wheel radius"},
    {"hal.odrive_can.track_width_m", [](C& c) -> auto& { return c.hal.odrive_can.track_width_m; }, "m",
     open_closed(0, 3), "distance between the wheels"},
    {"hal.odrive_can.right_mirrored", [](C& c) -> auto& { return c.hal.odrive_can.right_mirrored; }, "", {},
     "the right motor is mounted mirrored: its turns count backwards"},
    {"hal.odrive_can.max_linear_mps", [](C& c) -> auto& { return c.hal.odrive_can.max_linear_mps; }, "m/s",
     open_closed(0, 5), "the driver clamps every twist to this speed"},
    {"hal.odrive_can.max_angular_radps", [](C& c) -> auto& { return c.hal.odrive_can.max_angular_radps; },
     "rad/s", open_closed(0, 10), "the driver clamps every twist to this turn rate"},
    {"hal.odrive_can.timeout_s", [](C& c) -> auto& { return c.hal.odrive_can.timeout_s; }, "s", closed(0.02, 2),
     "no encoder estimate for this long: the base is stale and the robot stops"},
    {"hal.odrive_can.watchdog_timeout_s", [](C& c) -> auto& { return c.hal.odrive_can.watchdog_timeout_s; }, "s",
     closed(0.05, 5), "the ODrive's own axis watchdog: the motors stop when cmnd goes quiet this long"},
    {"hal.odrive_can.firmware", [](C& c) -> auto& { return c.hal.odrive_can.firmware; }, "", {},
     "the ODrive firmware's CAN Simple dialect, 0.5 or 0.6"},
    {"hal.odrive_can.watchdog_set_over_usb", [](C& c) -> auto& { return c.hal.odrive_can.watchdog_set_over_usb; }, "",
     {}, "FW 0.5: you enabled the axis watchdog with odrivetool (CAN cannot); the driver refuses to drive otherwise"},
    {"hal.odrive_can.endpoint_enable_watchdog",
     [](C& c) -> auto& { return c.hal.odrive_can.endpoint_enable_watchdog; }, "", closed(0, 65535),
     "FW 0.6: endpoint id of axis0.config.enable_watchdog (flat_endpoints.json of your firmware)"},
    {"hal.odrive_can.endpoint_watchdog_timeout",
     [](C& c) -> auto& { return c.hal.odrive_can.endpoint_watchdog_timeout; }, "", closed(0, 65535),
     "FW 0.6: endpoint id of axis0.config.watchdog_timeout"},
    {"hal.realsense.enabled", [](C& c) -> auto& { return c.hal.realsense.enabled; }, "", {},
     "stream the RealSense depth camera (its frames feed perception.mode depth and fused)"},
    {"hal.realsense.color", [](C& c) -> auto& { return c.hal.realsense.color; }, "", {},
     "also stream the RealSense's colour camera (YUYV at width_px x height_px) for perception.mode rgb"},
    {"hal.realsense.serial", [](C& c) -> auto& { return c.hal.realsense.serial; }, "", {},
     "the camera's serial number; empty: the only RealSense attached"},
    {"hal.realsense.width_px", [](C& c) -> auto& { return c.hal.realsense.width_px; }, "px", closed(320, 1280),
     "depth width: 848 or 640"},
    {"hal.realsense.height_px", [](C& c) -> auto& { return c.hal.realsense.height_px; }, "px", closed(240, 720),
     "depth height: 480"},
    {"hal.realsense.fps", [](C& c) -> auto& { return c.hal.realsense.fps; }, "Hz", closed(6, 90), "15 or 30"},
    {"hal.realsense.depth_units_m", [](C& c) -> auto& { return c.hal.realsense.depth_units_m; }, "m",
     open_closed(0, 0.01), "metres per Z16 count"},
    {"hal.realsense.fx", [](C& c) -> auto& { return c.hal.realsense.fx; }, "px", open_closed(0, 5000), "focal length x"},
    {"hal.realsense.fy", [](C& c) -> auto& { return c.hal.realsense.fy; }, "px", open_closed(0, 5000), "focal length y"},
    {"hal.realsense.ppx", [](C& c) -> auto& { return c.hal.realsense.ppx; }, "px", closed(0, 2000), "principal point x"},
    {"hal.realsense.ppy", [](C& c) -> auto& { return c.hal.realsense.ppy; }, "px", closed(0, 2000), "principal point y"},
    {"hal.realsense.mount_x_m", [](C& c) -> auto& { return c.hal.realsense.mount_x_m; }, "m", closed(-1, 1),
     "the camera ahead of the robot's centre"},
    {"hal.realsense.mount_y_m", [](C& c) -> auto& { return c.hal.realsense.mount_y_m; }, "m", closed(-1, 1),
     "the camera left of the robot's centre"},
    {"hal.realsense.mount_z_m", [](C& c) -> auto& { return c.hal.realsense.mount_z_m; }, "m", closed(0, 2),
     "the camera above the floor"},
    {"hal.realsense.mount_roll_deg", [](C& c) -> auto& { return c.hal.realsense.mount_roll_rad; }, "deg",
     closed(-180, 180), "camera roll", kDegToRad},
    {"hal.realsense.mount_pitch_deg", [](C& c) -> auto& { return c.hal.realsense.mount_pitch_rad; }, "deg",
     closed(-90, 90), "camera pitch, positive looking down", kDegToRad},
    {"hal.realsense.mount_yaw_deg", [](C& c) -> auto& { return c.hal.realsense.mount_yaw_rad; }, "deg",
     closed(-180, 180), "camera yaw, counter-clockwise", kDegToRad},
    {"hal.realsense.decimation", [](C& c) -> auto& { return c.hal.realsense.decimation; }, "", closed(1, 16),
     "use every Nth pixel in both directions"},
    {"hal.realsense.min_depth_m", [](C& c) -> auto& { return c.hal.realsense.min_depth_m; }, "m", closed(0, 10),
     "nearer points are dropped"},
    {"hal.realsense.max_depth_m", [](C& c) -> auto& { return c.hal.realsense.max_depth_m; }, "m", open_closed(0, 20),
     "farther points are dropped"},
    {"hal.realsense.timeout_s", [](C& c) -> auto& { return c.hal.realsense.timeout_s; }, "s", closed(0.1, 10),
     "no frame for this long: reset the camera once, then it has failed"},
    {"hal.emulator.world", [](C& c) -> auto& { return c.hal.emulator.world; }, "", {},
     "cmn-hw emulate: the world behind the emulated devices, ROS map_server YAML, relative to this file"},
    {"hal.emulator.seed", [](C& c) -> auto& { return c.hal.emulator.seed; }, "", {},
     "cmn-hw emulate: seed of the world's noise and of a random start"},
    {"hal.emulator.start", [](C& c) -> auto& { return c.hal.emulator.start; }, "", {},
     "cmn-hw emulate: the robot's true start pose, world frame; absent: random free pose"},
    {"hal.emulator.rplidar_model", [](C& c) -> auto& { return c.hal.emulator.rplidar_model; }, "", {},
     "cmn-hw emulate: which RPLIDAR to emulate, a1, a2m8, a3 or s1"},
    {"hal.emulator.registration", [](C& c) -> auto& { return c.hal.emulator.registration; }, "", {},
     "cmn-hw emulate: *.reg.yaml of the coarse map on the world, so `pose` reports the true cell"},
    {"hal.sim.world", [](C& c) -> auto& { return c.hal.sim.world; }, "", {},
     "ground-truth world, ROS map_server YAML, relative to this file; required with hal.kind sim"},
    {"hal.sim.time_scale", [](C& c) -> auto& { return c.hal.sim.time_scale; }, "", open_closed(0, 100),
     "simulated seconds per wall-clock second (1 = real time)"},
    {"hal.sim.seed", [](C& c) -> auto& { return c.hal.sim.seed; }, "", {},
     "seed of every random draw of the simulator (start pose, noise)"},
    {"hal.sim.start", [](C& c) -> auto& { return c.hal.sim.start; }, "", {},
     "start pose in the world's frame; unset: a random free pose from the seed"},
    {"hal.sim.registration", [](C& c) -> auto& { return c.hal.sim.registration; }, "", {},
     "where the coarse map lies on the world (*.reg.yaml), relative to this file; only to report the true cell in metrics"},
    {"hal.sim.lidar.beams", [](C& c) -> auto& { return c.hal.sim.params.lidar.beams; }, "",
     closed(4, static_cast<double>(hal::kMaxScanBeams)), "LiDAR beams over 360 degrees"},
    {"hal.sim.lidar.range_min_m", [](C& c) -> auto& { return c.hal.sim.params.lidar.range_min_m; }, "m",
     closed(0, 1), "shorter returns are no return"},
    {"hal.sim.lidar.range_max_m", [](C& c) -> auto& { return c.hal.sim.params.lidar.range_max_m; }, "m",
     open_closed(0, 100), "a wall farther away gives no return"},
    {"hal.sim.lidar.range_noise_sigma_m",
     [](C& c) -> auto& { return c.hal.sim.params.lidar.range_noise_sigma_m; }, "m", closed(0, 1),
     "Gaussian noise on every range"},
    {"hal.sim.lidar.dropout_probability",
     [](C& c) -> auto& { return c.hal.sim.params.lidar.dropout_probability; }, "", closed(0, 1),
     "chance that a beam returns nothing"},
    {"hal.sim.noise.forward_fraction_sigma",
     [](C& c) -> auto& { return c.hal.sim.params.noise.forward_fraction_sigma; }, "", closed(0, 1),
     "forward distance error, sigma as a fraction of the commanded distance"},
    {"hal.sim.noise.pivot_sigma_deg", [](C& c) -> auto& { return c.hal.sim.params.noise.pivot_sigma_rad; },
     "deg", closed(0, 45), "error of a quarter-turn pivot, sigma (scales with the angle)", kDegToRad},
    {"hal.sim.noise.yaw_drift_sigma_rad_per_m",
     [](C& c) -> auto& { return c.hal.sim.params.noise.yaw_drift_sigma_rad_per_m; }, "rad", closed(0, 1),
     "heading random walk while driving, sigma after 1 m"},
    {"hal.sim.depth_camera", [](C& c) -> auto& { return c.hal.sim.depth_camera; }, "", {},
     "a simulated D435 depth camera (212 x 120 after decimation) that sees the invisible obstacles as table tops"},
    {"hal.sim.color_camera", [](C& c) -> auto& { return c.hal.sim.color_camera; }, "", {},
     "the same simulated camera's colour stream (floor, walls and table tops in flat colours) for perception.mode rgb"},
    {"hal.sim.camera_height_m", [](C& c) -> auto& { return c.hal.sim.camera_height_m; }, "m", closed(0.1, 2),
     "the simulated depth camera's height over the floor (level, facing forward)"},
    {"hal.sim.invisible_fraction", [](C& c) -> auto& { return c.hal.sim.params.invisible_fraction; }, "",
     closed(0, 1), "share of small obstacles the LiDAR misses but the robot hits (table tops)"},
    {"hal.sim.invisible_max_area_m2", [](C& c) -> auto& { return c.hal.sim.params.invisible_max_area_m2; },
     "m^2", closed(0, 100), "largest obstacle that may be invisible"},
    // map
    {"map.coarse", [](C& c) -> auto& { return c.map.coarse; }, "", {},
     "the coarse map (.cmap, .png, ...), relative to this file", 1.0, true},
    {"map.cell_size_hint_m", [](C& c) -> auto& { return c.map.cell_size_hint_m; }, "m", open_closed(0, 100),
     "the map's cell size if roughly known: the centre of the scale prior (map.scale estimate) or the exact "
     "size (map.scale known); sets the first step and grid span"},
    {"map.scale", [](C& c) -> auto& { return c.map.scale; }, "", {},
     "estimate: the robot estimates the map's metres per cell while it localizes; known: "
     "map.cell_size_hint_m is exact"},
    {"map.scale_hint_spread", [](C& c) -> auto& { return c.map.scale_hint_spread; }, "", closed(1, 10),
     "with a hint: the scale is searched from hint / this to hint x this"},
    {"map.scale_min_m_per_cell", [](C& c) -> auto& { return c.map.scale_min_m_per_cell; }, "m",
     open_closed(0, 100), "without a hint: the smallest cell size considered"},
    {"map.scale_max_m_per_cell", [](C& c) -> auto& { return c.map.scale_max_m_per_cell; }, "m",
     open_closed(0, 100), "without a hint: the largest cell size considered"},
    {"map.scale_per_axis", [](C& c) -> auto& { return c.map.scale_per_axis; }, "", {},
     "estimate the scale along the map's columns and rows apart (a sketch stretched one way)"},
    // robot
    {"robot.radius_m", [](C& c) -> auto& { return c.robot.radius_m; }, "m", open_closed(0, 1),
     "footprint radius: clearance checks (and the simulated robot's size)"},
    // control
    {"control.rate_hz", [](C& c) -> auto& { return c.control.rate_hz; }, "Hz", closed(50, 1000),
     "control loop rate"},
    {"control.min_linear_mps", [](C& c) -> auto& { return c.control.min_linear_mps; }, "m/s", closed(0, 0.3),
     "slowest forward speed while a move is unfinished (overcomes static friction)"},
    {"control.max_linear_mps", [](C& c) -> auto& { return c.control.max_linear_mps; }, "m/s",
     open_closed(0, 0.7), "fastest forward speed (Kobuki's limit is 0.7)"},
    {"control.min_angular_radps", [](C& c) -> auto& { return c.control.min_angular_radps; }, "rad/s",
     closed(0, 1), "slowest turn rate while a pivot is unfinished"},
    {"control.max_angular_radps", [](C& c) -> auto& { return c.control.max_angular_radps; }, "rad/s",
     open_closed(0, 3.14), "fastest turn rate"},
    {"control.pivot_tolerance_deg", [](C& c) -> auto& { return c.control.pivot_tolerance_rad; }, "deg",
     open_closed(0, 10), "a pivot is done within this of its target yaw", kDegToRad},
    {"control.forward_tolerance_m", [](C& c) -> auto& { return c.control.forward_tolerance_m; }, "m",
     open_closed(0, 0.1), "a forward move is done within this of its distance"},
    {"control.max_linear_accel_mps2", [](C& c) -> auto& { return c.control.max_linear_accel_mps2; },
     "m/s^2", open_closed(0, 5), "forward speed ramp"},
    {"control.max_angular_accel_radps2", [](C& c) -> auto& { return c.control.max_angular_accel_radps2; },
     "rad/s^2", open_closed(0, 20), "turn rate ramp"},
    // safety
    {"safety.footprint_margin_m", [](C& c) -> auto& { return c.safety.footprint_margin_m; }, "m", closed(0, 0.3),
     "obstacle stop: added to robot.radius_m at the sides and ahead of the footprint corridor"},
    {"safety.stop_latency_s", [](C& c) -> auto& { return c.safety.stop_latency_s; }, "s", closed(0, 1),
     "obstacle stop: scan-to-standstill delay (loop, driver, firmware) added to the stopping distance"},
    {"safety.max_scan_age_s", [](C& c) -> auto& { return c.safety.max_scan_age_s; }, "s", open_closed(0, 1),
     "an older scan counts as none: no linear motion"},
    {"safety.sector_half_angle_deg", [](C& c) -> auto& { return c.safety.sector_half_angle_rad; }, "deg",
     closed(30, 180), "the sector in the direction of travel that must be seen", kDegToRad},
    {"safety.min_valid_returns", [](C& c) -> auto& { return c.safety.min_valid_returns; }, "", closed(1, 2048),
     "fewer valid returns in the sector: the scan is blind there and forbids the move"},
    {"safety.min_covered_fraction", [](C& c) -> auto& { return c.safety.min_covered_fraction; }, "",
     closed(0.1, 1), "share of the sector's 10-degree bins that must hold a valid return"},
    // navigation: the filter
    {"navigation.filter.gamma", [](C& c) -> auto& { return c.navigation.filter.gamma; }, "",
     open_closed(0, 20), "likelihood exponent (sharper above 1)"},
    {"navigation.filter.likelihood_floor", [](C& c) -> auto& { return c.navigation.filter.likelihood_floor; },
     "", open(0, 1), "lower bound of a likelihood"},
    {"navigation.filter.binarize", [](C& c) -> auto& { return c.navigation.filter.binarize; }, "", {},
     "threshold the local occupancy at 0.5 before comparing"},
    {"navigation.filter.occupied_saturation",
     [](C& c) -> auto& { return c.navigation.filter.occupied_saturation; }, "", open_closed(0, 1),
     "an occupied cell is fully matched from this occupied fraction of its block (1: plain MSE)"},
    {"navigation.filter.patch_cells", [](C& c) -> auto& { return c.navigation.filter.patch_cells; }, "cells",
     closed(3, 7), "side of the neighbourhood compared with the local grid: 3, 5 or 7"},
    {"navigation.filter.subcells", [](C& c) -> auto& { return c.navigation.filter.subcells; }, "",
     closed(1, 4), "sub-cell states per cell and axis (more than 1 needs patch_cells 3 or 5)"},
    // navigation: local occupancy
    {"navigation.grid.size_px", [](C& c) -> auto& { return c.navigation.grid.size_px; }, "px",
     closed(8, 4096), "side of the local occupancy grid; it spans patch_cells x assumed_cell_m"},
    {"navigation.rays.ray_width_px", [](C& c) -> auto& { return c.navigation.rays.ray_width_px; }, "px",
     closed(1, 15), "LiDAR rays drawn this wide"},
    {"navigation.rays.conical_rays", [](C& c) -> auto& { return c.navigation.rays.conical_rays; }, "", {},
     "widen rays with distance instead (overrides ray_width_px)"},
    // navigation: the policy
    {"navigation.policy.explore_below_p", [](C& c) -> auto& { return c.navigation.policy.explore_below_p; },
     "", closed(0, 1), "explore while the estimate's mass is below this; plan above"},
    {"navigation.policy.confidence_radius_cells",
     [](C& c) -> auto& { return c.navigation.policy.confidence_radius_cells; }, "cells", closed(0, 3),
     "the estimate's mass sums its heading's cells within this radius"},
    {"navigation.policy.arrival_needs_estimate_on_goal",
     [](C& c) -> auto& { return c.navigation.policy.arrival_needs_estimate_on_goal; }, "", {},
     "arrival also needs the estimate itself on the goal cell"},
    {"navigation.policy.arrive_above_p", [](C& c) -> auto& { return c.navigation.policy.arrive_above_p; }, "",
     open_closed(0, 1), "arrival when the goal area's mass (all headings) reaches this"},
    {"navigation.policy.wall_ahead_fraction",
     [](C& c) -> auto& { return c.navigation.policy.wall_ahead_fraction; }, "", open(0, 1),
     "a wall is ahead when more of the front-centre block is occupied"},
    {"navigation.policy.max_consecutive_turns",
     [](C& c) -> auto& { return c.navigation.policy.max_consecutive_turns; }, "", closed(1, 100),
     "after this many turns in a row, drive forward if it can"},
    {"navigation.policy.estimate_switch_ratio",
     [](C& c) -> auto& { return c.navigation.policy.estimate_switch_ratio; }, "", closed(1, 100),
     "the estimate moves only to a state this many times more probable"},
    {"navigation.policy.belief_planning", [](C& c) -> auto& { return c.navigation.policy.belief_planning; },
     "", {}, "choose the action best over the whole belief (QMDP), not the estimate's A* step"},
    {"navigation.policy.heading_trim_max_deg",
     [](C& c) -> auto& { return c.navigation.policy.heading_trim_max_rad; }, "deg", closed_open(0, 45),
     "line up with walls within this angle of the robot's axes (0: never)", kDegToRad},
    {"navigation.policy.arrive_when_goal_blocked",
     [](C& c) -> auto& { return c.navigation.policy.arrive_when_goal_blocked; }, "", {},
     "arrive next to a goal that cannot be entered, facing it"},
    {"navigation.policy.seek_evidence_at_goal",
     [](C& c) -> auto& { return c.navigation.policy.seek_evidence_at_goal; }, "", {},
     "on the goal but unsure: drive on to a wall for a better scan"},
    {"navigation.policy.arrival_confirmations",
     [](C& c) -> auto& { return c.navigation.policy.arrival_confirmations; }, "", closed(1, 10),
     "measurements from different spots that must agree before arrival"},
    // navigation: motion model
    {"navigation.step_m", [](C& c) -> auto& { return c.navigation.step_m; }, "m", open_closed(0, 10),
     "distance of one forward action (map.scale known; estimated, it follows the scale)"},
    {"navigation.assumed_cell_m", [](C& c) -> auto& { return c.navigation.assumed_cell_m; }, "m",
     open_closed(0, 10), "cell size the filter assumes when it moves the belief"},
    {"navigation.odometry_sigma_fraction", [](C& c) -> auto& { return c.navigation.odometry_sigma_fraction; },
     "", closed(0, 1), "odometry distance error the filter assumes, sigma as a fraction"},
    {"navigation.measure_after_m", [](C& c) -> auto& { return c.navigation.measure_after_m; }, "m",
     closed(0, 10), "measure only after translating this far (a pivot adds no new evidence)"},
    {"navigation.uniform_mix", [](C& c) -> auto& { return c.navigation.uniform_mix; }, "", closed_open(0, 1),
     "belief mixed with uniform per iteration (recovery from a kidnapping)"},
    {"navigation.collapse_mix", [](C& c) -> auto& { return c.navigation.collapse_mix; }, "", closed_open(0, 1),
     "uniform mixed in when a scan fits the belief worse than a random place (the truth lost; 0: never)"},
    {"navigation.collapse_log_ratio", [](C& c) -> auto& { return c.navigation.collapse_log_ratio; }, "",
     open(-50, 0), "log of evidence over a uniform belief's evidence below which the truth counts as lost"},
    {"navigation.fit_drop_nats", [](C& c) -> auto& { return c.navigation.fit_drop_nats; }, "nats", closed(0, 50),
     "also mix when a scan's log evidence falls this far below its running average (0: never)"},
    {"navigation.fit_alpha", [](C& c) -> auto& { return c.navigation.fit_alpha; }, "", open_closed(0, 1),
     "weight of each measurement in that running average"},
    {"navigation.fit_drop_sigmas", [](C& c) -> auto& { return c.navigation.fit_drop_sigmas; }, "", closed(0, 20),
     "the fall must also exceed this many standard deviations of the fit about that average (0: no such test)"},
    {"navigation.policy.align_at_start", [](C& c) -> auto& { return c.navigation.policy.align_at_start; }, "", {},
     "until the first trim, line up with the walls at any angle up to 44 degrees"},
    {"navigation.seek_information", [](C& c) -> auto& { return c.navigation.seek_information; }, "", {},
     "explore where the likeliest states would see different things (measured worse on 2 of 3 maps)"},
    {"navigation.clearance_margin_m", [](C& c) -> auto& { return c.navigation.clearance_margin_m; }, "m",
     closed(0, 1), "free margin beside the footprint before a forward action"},
    {"navigation.blocked_below_fraction", [](C& c) -> auto& { return c.navigation.blocked_below_fraction; },
     "", closed(0, 1), "a forward move ending shorter than this fraction marks the cell ahead blocked"},
    {"navigation.blocked_memory_steps", [](C& c) -> auto& { return c.navigation.blocked_memory_steps; },
     "steps", closed(0, 100000), "iterations a blocked cell stays blocked for the planner"},
    {"navigation.mode", [](C& c) -> auto& { return c.continuous.mode; }, "", {},
     "discrete: stop, measure, one action per cell (seed 3.2); continuous: a particle filter and path tracking, "
     "a timed twist every navigation.continuous.period_s (seed 3.3)"},
    {"navigation.continuous.period_s", [](C& c) -> auto& { return c.continuous.period_s; }, "s", closed(0.02, 2),
     "continuous: one iteration (measurement, filter, plan, twist); the twist's deadline is twice this"},
    {"navigation.continuous.tracker", [](C& c) -> auto& { return c.continuous.tracker; }, "", {},
     "continuous: rpp (regulated pure pursuit) or thesis (the thesis's controller)"},
    {"navigation.continuous.measurement", [](C& c) -> auto& { return c.continuous.measurement; }, "", {},
     "continuous: the particles' measurement, field (likelihood field) or patch (the thesis's MSE)"},
    {"navigation.continuous.max_particles", [](C& c) -> auto& { return c.continuous.max_particles; }, "",
     closed(100, 10000000), "continuous: particles at the start, and the most KLD sampling keeps"},
    {"navigation.continuous.min_particles", [](C& c) -> auto& { return c.continuous.min_particles; }, "",
     closed(10, 10000000), "continuous: the fewest particles KLD sampling keeps"},
    {"navigation.continuous.max_linear_mps", [](C& c) -> auto& { return c.continuous.max_linear_mps; }, "m/s",
     open_closed(0, 2), "continuous: the path tracker's cruise speed (the control limits still apply)"},
    {"navigation.continuous.update_min_d_m", [](C& c) -> auto& { return c.continuous.update_min_d_m; }, "m",
     closed(0, 2), "continuous: the filter updates after this much travel (AMCL's update_min_d)..."},
    {"navigation.continuous.update_min_a_deg", [](C& c) -> auto& { return c.continuous.update_min_a_rad; }, "deg",
     closed(0, 90), "continuous: ...or this much turn (AMCL's update_min_a)", kDegToRad},
    {"navigation.continuous.filter_threads", [](C& c) -> auto& { return c.continuous.filter_threads; }, "",
     closed(1, 64), "continuous: threads weighing the particles, the worker's own included (same results for any)"},
    {"navigation.continuous.rival_window_scans", [](C& c) -> auto& { return c.continuous.rival_window_scans; }, "",
     closed(0, 64), "continuous: before an arrival, these recent scans are scored over the whole map, and a place "
     "that fits them as well stops the arrival (0: no check; under a second on a 128 x 128 cell map)"},
    // perception (issue 13)
    {"perception.mode", [](C& c) -> auto& { return c.perception.mode; }, "", {},
     "discrete mode's measurement: lidar (the scan), depth (a four-pivot depth panorama), fused (both) or rgb "
     "(a four-pivot colour panorama through perception.rgb_model); depth and fused need a depth camera "
     "(hal.sim.depth_camera or hal.realsense.enabled), rgb a colour camera (hal.sim.color_camera or "
     "hal.realsense.color)"},
    {"perception.rgb_model", [](C& c) -> auto& { return c.perception.rgb_model; }, "", {},
     "rgb: the ONNX network, 1x3x224x896 in (front|right|back|left, RGB, ImageNet mean and std) and 1x1x128x128 "
     "p(occupied) out (docs/perception.md); checked when the config loads. cmn ships no trained weights"},
    {"perception.corner_fill", [](C& c) -> auto& { return c.perception.corner_fill; }, "", {},
     "depth alone: fill a grid corner that is more than 20% occupied (the thesis's corner fill)"},
    {"perception.min_height_m", [](C& c) -> auto& { return c.perception.min_height_m; }, "m", closed(0, 1),
     "depth: a point this high over the floor or higher is an obstacle (lower is floor)..."},
    {"perception.max_height_m", [](C& c) -> auto& { return c.perception.max_height_m; }, "m", closed(0.1, 3),
     "...up to this height (higher passes over the robot)"},
    {"perception.max_depth_m", [](C& c) -> auto& { return c.perception.max_depth_m; }, "m", closed(0.5, 10),
     "depth: the farthest depth trusted (a D435's error grows with the square of the distance)"},
    {"perception.frame_timeout_s", [](C& c) -> auto& { return c.perception.frame_timeout_s; }, "s", closed(0.05, 10),
     "depth: a view waits this long for a frame taken after its pivot; none, and the iteration uses the LiDAR alone"},
    {"perception.obstacle_memory_s", [](C& c) -> auto& { return c.perception.obstacle_memory_s; }, "s", closed(0, 600),
     "depth: what the views saw in the way joins the LiDAR in the control loop's obstacle stop this long after it "
     "was last seen (kept while the robot is within 1 m of it), dropped 2.5 m away (a level camera sees a table "
     "top only from further off; 0: the camera does not feed the stop)"},
    // status socket and supervisor
    {"status.socket", [](C& c) -> auto& { return c.status.socket; }, "", {},
     "Unix socket of the status server; a relative path is relative to this file's folder (cmnd --socket "
     "overrides it)"},
    {"status.group", [](C& c) -> auto& { return c.status.group; }, "", {},
     "only root, cmnd's own user and this group may send motion commands; empty (or a group this machine "
     "lacks, with a warning): only root and cmnd's user"},
    {"supervisor.rate_hz", [](C& c) -> auto& { return c.supervisor.rate_hz; }, "Hz", closed(2, 10),
     "watchdog checks per second (faster when WatchdogSec asks for it)"},
    {"supervisor.worker_timeout_s", [](C& c) -> auto& { return c.supervisor.worker_timeout_s; }, "s",
     closed(1, 60), "a worker silent this long is hung: the robot halts and the watchdog is withheld"},
};

using config_detail::Overloaded;

}  // namespace

std::span<const KeySpec> config_schema() { return kSchema; }

const KeySpec* find_key(std::string_view key) {
  for (const KeySpec& k : kSchema)
    if (k.key == key) return &k;
  return nullptr;
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string range_text(const ValueRange& r) {
  return std::string(r.lo_open ? "(" : "[") + number_text(r.lo) + ", " + number_text(r.hi) +
         (r.hi_open ? ")" : "]");
}

std::string type_name(const KeySpec& k) {
  return std::visit(
      Overloaded{
          [](FieldRef<bool>) -> std::string { return "boolean"; },
          [](FieldRef<int>) -> std::string { return "integer"; },
          [](FieldRef<std::uint64_t>) -> std::string { return "integer >= 0"; },
          [](FieldRef<float>) -> std::string { return "number"; },
          [](FieldRef<double>) -> std::string { return "number"; },
          [](FieldRef<std::optional<double>>) -> std::string { return "number"; },
          [](FieldRef<std::string>) -> std::string { return "string"; },
          [](FieldRef<std::filesystem::path>) -> std::string { return "path"; },
          [](FieldRef<std::optional<Pose2>>) -> std::string { return "[x_m, y_m, yaw_rad]"; },
          [](FieldRef<HalKind>) -> std::string { return "sim | devices"; },
      },
      k.field);
}

std::string value_text(const KeySpec& k, DaemonConfig& config) {
  return std::visit(
      Overloaded{
          [&](FieldRef<bool> f) -> std::string { return f(config) ? "true" : "false"; },
          [&](FieldRef<int> f) -> std::string { return std::to_string(f(config)); },
          [&](FieldRef<std::uint64_t> f) -> std::string { return std::to_string(f(config)); },
          [&](FieldRef<float> f) -> std::string { return number_text(f(config) / k.scale); },
          [&](FieldRef<double> f) -> std::string { return number_text(f(config) / k.scale); },
          [&](FieldRef<std::optional<double>> f) -> std::string {
            const auto& v = f(config);
            return v ? number_text(*v / k.scale) : "unset";
          },
          [&](FieldRef<std::string> f) -> std::string { return f(config).empty() ? "''" : f(config); },
          [&](FieldRef<std::filesystem::path> f) -> std::string {
            const auto& p = f(config);
            return p.empty() ? "unset" : p.string();
          },
          [&](FieldRef<std::optional<Pose2>> f) -> std::string {
            const auto& v = f(config);
            if (!v) return "unset";
            return "[" + number_text(v->x()) + ", " + number_text(v->y()) + ", " + number_text(v->yaw_rad) + "]";
          },
          [&](FieldRef<HalKind> f) -> std::string { return hal_kind_name(f(config)); },
      },
      k.field);
}

const char* hal_kind_name(HalKind k) {
  switch (k) {
    case HalKind::kSim: return "sim";
    case HalKind::kDevices: return "devices";
  }
  return "?";
}

}  // namespace cmn
