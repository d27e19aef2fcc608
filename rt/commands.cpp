#include "rt/commands.hpp"

namespace cmn::rt {

const char* command_kind_name(CommandKind k) {
  switch (k) {
    case CommandKind::kPivotTo: return "pivot_to";
    case CommandKind::kForward: return "forward";
    case CommandKind::kTwist: return "twist";
    case CommandKind::kStop: return "stop";
    case CommandKind::kResetOdometryFrame: return "reset_odometry_frame";
    case CommandKind::kClearFault: return "clear_fault";
  }
  return "?";
}

const char* event_kind_name(EventKind k) {
  switch (k) {
    case EventKind::kDone: return "done";
    case EventKind::kBlocked: return "blocked";
    case EventKind::kTimeout: return "timeout";
    case EventKind::kFault: return "fault";
    case EventKind::kCancelled: return "cancelled";
    case EventKind::kObstacleStop: return "obstacle_stop";
    case EventKind::kStaleScan: return "stale_scan";
    case EventKind::kFaultLatched: return "fault_latched";
  }
  return "?";
}

}  // namespace cmn::rt
