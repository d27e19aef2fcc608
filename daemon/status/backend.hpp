#pragma once
// What the status server asks of the daemon. Implemented by the daemon's wiring; the server only
// parses requests, checks who may send them and formats the replies.
//
// Thread contract: every method is called on the status thread, one at a time. An implementation
// hands motion requests to the worker through its own bounded queue and returns without waiting
// for the robot to move; it must return promptly (the server serves every client from this one
// thread) and should not throw (a throw becomes an error reply with its message).

#include <string>

#include <nlohmann/json.hpp>

#include "daemon/status/snapshot.hpp"

namespace cmn::status {

// The outcome of a command: ok, or the reason it was refused, for people ("goal (40, 3) is
// outside the 30 x 18 map").
struct CommandResult {
  bool ok = true;
  std::string error;

  static CommandResult success() { return {}; }
  static CommandResult failure(std::string why) { return {false, std::move(why)}; }
};

struct StatusBackend {
  virtual ~StatusBackend() = default;

  // The latest published snapshot (a copy).
  virtual StatusSnapshot snapshot() = 0;
  // Drive to (row, col); refused when the cell is outside the map or not free.
  virtual CommandResult set_goal(int row, int col) = 0;
  // Hold still, keeping goal and belief; `resume` continues.
  virtual CommandResult pause() = 0;
  // Continue after `pause`, and clear a latched stop.
  virtual CommandResult resume() = 0;
  // Latched e-stop: zero twist now, no motion until `resume`.
  virtual CommandResult stop() = 0;
  // Forget the estimate: the belief starts uniform again.
  virtual CommandResult relocalize() = 0;
  // Counters and timings for monitoring, any JSON object.
  virtual nlohmann::json metrics() = 0;
};

}  // namespace cmn::status
