#pragma once
// The hand-offs between cmnd's threads (docs/DESIGN.md §4): commands worker -> control, events
// control -> worker, what the control thread publishes for status, and the stop signal that
// bypasses the queues. One producer and one consumer each for the queues; the control side only
// ever try_push / try_pop / write / reads the signal.

#include <array>
#include <cstdint>

#include "rt/commands.hpp"
#include "rt/control_step.hpp"
#include "rt/latest_slot.hpp"
#include "rt/periodic_loop.hpp"
#include "rt/spsc_queue.hpp"
#include "rt/stop_signal.hpp"

namespace cmn::daemon {

// What the control thread publishes once per period: the controller's state and its loop timing.
struct ControlReport {
  rt::ControllerState controller;
  std::uint64_t commands_rejected = 0;  // worker -> control pushes refused (queue full)
  std::uint64_t events_rejected = 0;    // control -> worker pushes refused
  std::uint64_t scans_seen = 0;
  std::uint64_t device_fault_periods = 0;  // periods a watched device was not running (no motion)
  std::uint64_t camera_merged_periods = 0;  // periods whose obstacle stop saw the camera's obstacles too
};

// What the depth camera saw in the way (issue 13: table tops and shelves the LiDAR's plane passes
// over), as points in the controllers' odometry frame, for the obstacle stop: the control thread
// adds each as a return to the LiDAR's scan, placed by its current pose, until valid_until_ns.
// The points stay where they were seen as the robot moves and turns; the camera sees only ahead.
inline constexpr std::size_t kMaxCameraObstacles = 1024;  // ObstacleMemoryParams::capacity's default
struct CameraObstacles {
  hal::TimeNs valid_until_ns = 0;  // the control loop's clock; 0: none
  std::uint32_t count = 0;         // <= kMaxCameraObstacles
  std::array<float, kMaxCameraObstacles> x_m{}, y_m{};
};

struct ControlChannels {
  rt::SpscQueue<rt::Command, 16> commands;  // producer: worker; consumer: control
  rt::SpscQueue<rt::Event, 64> events;      // producer: control; consumer: worker
  rt::LatestSlot<ControlReport> report;     // writer: control; readers: worker, status
  rt::LatestSlot<CameraObstacles> camera_obstacles;  // writer: worker; reader: control
  rt::StopSignal stop;                      // setters: any thread; reader: control, each period
};

}  // namespace cmn::daemon
