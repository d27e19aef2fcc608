#pragma once
// One executor turns a navigator's decision into controller commands, and what the controllers
// did into what the navigator's prediction is told. The daemon's worker and cmn-sim's physics
// mode both use it, with the command channel as the seam (the worker: SPSC queues to the real
// control thread; cmn-sim: the same control law stepped in lockstep), so the simulator's success
// rates measure the daemon's own rules.
//
// The rules. The heading keeper is the cardinal yaw the robot holds, in the odometry frame:
//   - align_with_walls: before the first iteration the keeper is turned onto the walls the scan
//     shows (the map is drawn along them), so only four headings are left to tell apart;
//   - a heading trim moves the keeper to where the walls say the frame is (odometry's yaw drifts);
//   - a forward first pivots onto the keeper when the robot is off it by more than the pivot
//     tolerance (the forward's heading hold is a trim, not a turn), then drives one step along it;
//   - a turn moves the keeper by a quarter turn and pivots to it; a turn that does not complete
//     leaves the keeper where it was (the next command turns back to it) and the navigator is
//     not told (the belief keeps its heading);
//   - only something in the way is a block: a forward ended by a return inside the footprint
//     corridor (fault::kObstacle) or by the bumper. A stale or blind scan, a timeout, a cancel or
//     another fault says nothing about the cell ahead.
//
// Threads: one caller thread (the worker, or a cmn-sim trial), which also runs the channel.

#include <cstdint>
#include <functional>
#include <numbers>
#include <utility>

#include "daemon/navigator.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"
#include "rt/commands.hpp"

namespace cmn {

// How one command ended.
struct MotionOutcome {
  rt::EventKind kind = rt::EventKind::kDone;  // its terminal event (kTimeout when nobody answered)
  std::uint32_t flags = rt::fault::kNone;
  double travelled_m = 0.0;  // forward: odometry's distance along the target yaw
};

class CommandChannel {
 public:
  virtual ~CommandChannel() = default;
  // Sends `cmd` (the channel sets its id) and returns once its terminal event came; `name` says
  // what it is for, for status.
  virtual MotionOutcome run(const rt::Command& cmd, const char* name) = 0;
  // The same, doing `meanwhile` on the caller's thread while the command runs (the panorama
  // processes one view during the next pivot). This default does it before sending: right for a
  // channel whose commands take no wall-clock time (the lockstep simulator).
  virtual MotionOutcome run_while(const rt::Command& cmd, const char* name, const std::function<void()>& meanwhile) {
    meanwhile();
    return run(cmd, name);
  }
  // The control loop's odometry-frame yaw now.
  virtual double odometry_yaw_rad() = 0;
};

struct ExecutedAction {
  bool tell_navigator = false;  // call DiscreteNavigator::executed with the fields below
  double odometry_m = 0.0;      // forward: how far odometry says the robot went
  bool blocked = false;         // something is in the way (see the rules above)
  int commands = 0;             // sent for this action
  int timeouts = 0;             // of those, ended by a timeout
  std::uint32_t flags = rt::fault::kNone;  // of the last command
  const char* command = "";     // for status: pivot_align, pivot_trim, forward, pivot_left, pivot_right
  const char* result = "";      // completed, blocked, timeout, aborted, failed
};

class ActionExecutor {
 public:
  ActionExecutor(double pivot_tolerance_rad, double step_m);

  // Returns what the alignment pivot did (command "" when the robot was aligned already).
  ExecutedAction align_with_walls(const Scan& scan, CommandChannel& channel);
  ExecutedAction execute(const Decision& d, CommandChannel& channel);
  // The depth panorama (issue 13, seed §3.2.2): capture(0, 0) where the robot stands, then three
  // left pivots to the keeper + 90, 180 and 270 degrees with capture(k, yaw) after each, yaw the
  // odometry's turn since view 0; then back onto the keeper. The keeper does not move and the
  // navigator is told nothing (the robot ends where it began). A pivot that does not complete ends
  // the panorama there, back onto the keeper: the views captured so far are what there is.
  // Returns the number of views captured (1..4) in `views`.
  //
  // With `process` as well, capture(k, yaw) only takes view k and process(k) turns it into what
  // is measured, during the pivot that follows it (run_while): each view but the last is
  // processed while the robot turns to the next (seed §3.2.2's own suggestion), the last on the
  // way back. Every captured view is processed once, in order, before this returns.
  template <class Capture>
  ExecutedAction panorama(CommandChannel& channel, Capture&& capture, int& views);
  template <class Capture, class Process>
  ExecutedAction panorama(CommandChannel& channel, Capture&& capture, Process&& process, int& views);

  double keeper_yaw_rad() const { return keeper_yaw_rad_; }

 private:
  // `meanwhile` (may be empty): CommandChannel::run_while's.
  MotionOutcome run(const rt::Command& cmd, const char* name, CommandChannel& channel, ExecutedAction& e,
                    const std::function<void()>& meanwhile = {});

  double pivot_tolerance_rad_;
  double step_m_;
  double keeper_yaw_rad_ = 0.0;
};

const char* outcome_text(const MotionOutcome& m);

template <class Capture>
ExecutedAction ActionExecutor::panorama(CommandChannel& channel, Capture&& capture, int& views) {
  return panorama(channel, std::forward<Capture>(capture), [](int) {}, views);
}

template <class Capture, class Process>
ExecutedAction ActionExecutor::panorama(CommandChannel& channel, Capture&& capture, Process&& process, int& views) {
  ExecutedAction e;
  int processed = 0;
  const std::function<void()> process_next = [&] {
    while (processed < views) process(processed++);
  };
  const auto pivot = [&](double yaw_rad) {
    return run(rt::Command::pivot_to(0, yaw_rad), "pivot_panorama", channel, e, process_next);
  };
  const double start = channel.odometry_yaw_rad();
  capture(0, 0.0);
  views = 1;
  for (int k = 1; k < 4; ++k) {
    if (pivot(wrap_angle_rad(keeper_yaw_rad_ + k * (std::numbers::pi / 2.0))).kind != rt::EventKind::kDone) break;
    capture(k, wrap_angle_rad(channel.odometry_yaw_rad() - start));
    views = k + 1;
  }
  pivot(keeper_yaw_rad_);
  process_next();  // a channel that ran `meanwhile` before the last capture
  return e;
}

}  // namespace cmn
