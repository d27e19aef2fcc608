#pragma once
// cmn-sim's physics mode: the simulated robot driven by the real per-tick control law
// (rt::ControlStep) in lockstep, one control period at a time on a simulated clock. Each tick
// reads the base state from wheel odometry (pose, speeds, stamp; the bumper from the last
// drive step's collision), hands the latest LiDAR scan to the obstacle stop, runs rt_step and
// applies its twist with WorldSim::drive for one period. The same loop as hal/sim's SimRobot in
// lockstep mode, without the HAL's queues, slots and threads.
//
// The LiDAR: ray casting is most of a trial's cost, so it is cast only where a reader needs it.
// While a forward runs (the only motion the obstacle stop gates) a scan is taken every
// 1 / lidar_rate_hz of sim time, never every tick. Before a command the caller hands in the scan
// it measured with at rest (use_scan), which is the LiDAR's latest: a forward starts on a fresh
// scan. During pivots and settling nothing is cast; the obstacle stop sees the scan go stale,
// which a pivot ignores.
//
// Threads: a value-like owner of its control step and odometry; one thread at a time. The
// WorldSim it drives is the caller's and must outlive it.

#include <cstdint>
#include <optional>
#include <vector>

#include "daemon/obstacle_memory.hpp"
#include "estimators/scan.hpp"
#include "hal/sim/wheel_odometry.hpp"
#include "hal/sim/world_sim.hpp"
#include "hal/types.hpp"
#include "rt/control_step.hpp"

namespace cmn::sim {

struct LockstepParams {
  rt::ControlStepParams control;
  OdometryNoiseParams odometry;
  double control_rate_hz = 100.0;  // [10, 10000], sim time: one rt_step and one drive per period
  double lidar_rate_hz = 10.0;     // (0, control_rate_hz], sim time
  // > 0, sim seconds: a command still running after this long is stopped and counts as a
  // timeout (the controllers' own timeouts normally end it first).
  double command_cap_s = 60.0;
  // >= 0, sim seconds: after a command ends, the wheels are given up to this long to come to
  // rest (their lag lets them coast) before the robot reports back.
  double settle_cap_s = 1.0;
  // The camera's returns (remember_returns): how long and how far they are kept, sim seconds.
  ObstacleMemoryParams camera_memory;

  // Throws std::invalid_argument naming the field and the reason (also ControlStepParams').
  void validate() const;
};

// How one command ended.
struct CommandOutcome {
  rt::EventKind kind = rt::EventKind::kDone;  // the terminal event; kTimeout when capped
  std::uint32_t flags = rt::fault::kNone;
  double travelled_m = 0.0;  // forward: odometry's distance along the target yaw
  bool collided = false;     // the bumper pressed during the command
  bool capped = false;       // stopped by command_cap_s
};

class LockstepRobot {
 public:
  // Validates (throws std::invalid_argument). The odometry is seeded from the world's physics
  // stream, so one world seed determines everything; its frame starts at the robot's pose now.
  LockstepRobot(WorldSim& world, const LockstepParams& params);

  // Sends `cmd` (its id is replaced by a fresh one) and steps until its terminal event, then
  // lets the wheels settle and clears a latched bumper fault once the bumper is released, so
  // the next command is not refused.
  CommandOutcome run(rt::Command cmd);
  // Continuous mode: sends `cmd` (a twist whose deadline outlasts `duration_s`, so that the next
  // twist replaces it as the worker's would) and steps duration_s of sim time with the LiDAR on,
  // without waiting for it to end or for the wheels to settle. A bumper latch is cleared once the
  // bumper releases, as run() does. The outcome's kind is kDone unless the command ended early.
  CommandOutcome drive_for(rt::Command cmd, double duration_s);
  // The LiDAR's latest scan (drive_for keeps it fresh at lidar_rate_hz).
  const Scan& latest_scan() const { return scan_; }
  // The robot at rest took `scan` now (e.g. the navigator's measurement): it becomes the latest
  // scan, and the next one is due a LiDAR period later.
  void use_scan(const Scan& scan);
  // Another sensor's returns (the depth camera's views, issue 13: append_depth_obstacles), robot
  // frame at the pose now: remembered in the odometry frame by the rule cmnd's worker uses
  // (daemon/obstacle_memory.hpp, LockstepParams::camera_memory on the sim clock) and added to
  // every scan the obstacle stop gets while they are remembered.
  void remember_returns(const Scan& returns);
  std::size_t remembered_returns() const { return memory_.size(); }

  // The control step's pose in the odometry frame (yaw 0 = the heading at construction).
  const rt::PlanarPose& odometry_pose() const { return control_.state().pose; }
  double pivot_tolerance_rad() const { return params_.control.controllers.pivot_tolerance_rad; }
  std::uint64_t ticks() const { return ticks_; }
  double sim_seconds() const;
  double true_distance_m() const { return true_distance_m_; }  // |distance| summed over ticks

 private:
  // One control period: rt_step with the current inputs, drive, odometry, clock, scan deadline.
  rt::StepOutput tick(std::optional<rt::Command> cmd, bool lidar_on);
  void take_scan();
  void settle();
  void clear_latched_fault();
  std::uint32_t next_id() { return ++last_id_; }

  WorldSim& world_;
  LockstepParams params_;
  rt::ControlStep control_;
  WheelOdometry odometry_;
  hal::TimeNs dt_ns_ = 0;
  hal::TimeNs lidar_period_ns_ = 0;
  hal::TimeNs now_ns_ = 0;  // the sim clock; starts at one period (a stamp of 0 is "no sample")
  hal::TimeNs start_ns_ = 0;
  hal::TimeNs next_scan_ns_ = 0;
  Scan scan_;
  hal::ScanSample latest_scan_;
  ObstacleMemory memory_;  // remember_returns', odometry frame
  Scan merged_;            // a scan with them
  bool bumper_ = false;  // the last drive step collided
  std::uint32_t last_id_ = 0;
  std::uint64_t ticks_ = 0;
  double true_distance_m_ = 0.0;
};

}  // namespace cmn::sim
