#include "daemon/action_executor.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "estimators/pose.hpp"
#include "estimators/wall_direction.hpp"

namespace cmn {

namespace {

constexpr double kQuarterTurn = std::numbers::pi / 2.0;

bool really_blocked(const MotionOutcome& m) {
  return (m.kind == rt::EventKind::kBlocked && (m.flags & rt::fault::kObstacle)) ||
         (m.kind == rt::EventKind::kFault && (m.flags & rt::fault::kBumper));
}

}  // namespace

const char* outcome_text(const MotionOutcome& m) {
  switch (m.kind) {
    case rt::EventKind::kDone: return "completed";
    case rt::EventKind::kBlocked: return "blocked";
    case rt::EventKind::kTimeout: return "timeout";
    case rt::EventKind::kCancelled: return "aborted";
    default: return "failed";
  }
}

ActionExecutor::ActionExecutor(double pivot_tolerance_rad, double step_m)
    : pivot_tolerance_rad_(pivot_tolerance_rad), step_m_(step_m) {
  if (!(pivot_tolerance_rad_ > 0.0 && pivot_tolerance_rad_ < kQuarterTurn))
    throw std::invalid_argument("action executor: pivot tolerance must be in (0, pi/2) rad");
  if (!(step_m_ > 0.0 && std::isfinite(step_m_))) throw std::invalid_argument("action executor: step must be > 0 m");
}

MotionOutcome ActionExecutor::run(const rt::Command& cmd, const char* name, CommandChannel& channel,
                                  ExecutedAction& e, const std::function<void()>& meanwhile) {
  const MotionOutcome m = meanwhile ? channel.run_while(cmd, name, meanwhile) : channel.run(cmd, name);
  ++e.commands;
  e.timeouts += m.kind == rt::EventKind::kTimeout ? 1 : 0;
  e.flags = m.flags;
  e.command = name;
  e.result = outcome_text(m);
  return m;
}

ExecutedAction ActionExecutor::align_with_walls(const Scan& scan, CommandChannel& channel) {
  ExecutedAction e;
  keeper_yaw_rad_ = channel.odometry_yaw_rad();
  const std::optional<double> wall = dominant_wall_direction_rad(scan);
  if (!wall || std::abs(*wall) <= pivot_tolerance_rad_) return e;
  keeper_yaw_rad_ = wrap_angle_rad(keeper_yaw_rad_ + *wall);
  run(rt::Command::pivot_to(0, keeper_yaw_rad_), "pivot_align", channel, e);
  return e;
}

ExecutedAction ActionExecutor::execute(const Decision& d, CommandChannel& channel) {
  ExecutedAction e;
  if (d.heading_trim_rad != 0.0) keeper_yaw_rad_ = wrap_angle_rad(channel.odometry_yaw_rad() + d.heading_trim_rad);
  if (d.action == Action::kForward) {
    if (std::abs(wrap_angle_rad(keeper_yaw_rad_ - channel.odometry_yaw_rad())) > pivot_tolerance_rad_) {
      const MotionOutcome t = run(rt::Command::pivot_to(0, keeper_yaw_rad_), "pivot_trim", channel, e);
      if (t.kind != rt::EventKind::kDone) return e;  // nothing moved along the keeper
    }
    // The navigator's step follows its scale estimate; step_m_ is the fallback for a decision
    // that does not say.
    const double step_m = d.forward_m > 0.0 && std::isfinite(d.forward_m) ? d.forward_m : step_m_;
    const MotionOutcome f = run(rt::Command::forward(0, step_m, keeper_yaw_rad_), "forward", channel, e);
    e.tell_navigator = true;
    e.odometry_m = f.travelled_m;
    e.blocked = really_blocked(f);
    return e;
  }
  const bool left = d.action == Action::kTurnLeft;
  const double before = keeper_yaw_rad_;
  keeper_yaw_rad_ = wrap_angle_rad(keeper_yaw_rad_ + (left ? kQuarterTurn : -kQuarterTurn));
  const MotionOutcome p = run(rt::Command::pivot_to(0, keeper_yaw_rad_), left ? "pivot_left" : "pivot_right", channel, e);
  if (p.kind == rt::EventKind::kDone) {
    e.tell_navigator = true;
  } else {
    keeper_yaw_rad_ = before;
  }
  return e;
}

}  // namespace cmn
