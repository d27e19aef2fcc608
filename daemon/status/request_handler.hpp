#pragma once
// The status protocol (docs/DESIGN.md §6.4): one request line in, one reply object out.
//
//   {"cmd": "status", "belief": false}         -> {"ok": true, "status": {...to_json(snapshot)...}}
//   {"cmd": "goal", "row": 3, "col": 7}        -> {"ok": true, "goal": {"row": 3, "col": 7}}
//   {"cmd": "pause"|"resume"|"stop"|"relocalize"} -> {"ok": true}
//   {"cmd": "metrics"}                          -> {"ok": true, "metrics": {...}}
//   {"cmd": "snapshot", "path": "/abs/x.png"}   -> {"ok": true, "path": "/abs/x.png"}   (cmnd writes it)
//   {"cmd": "snapshot"}                         -> {"ok": true, "png_base64": "...", "bytes": N}
// Any failure: {"ok": false, "error": "..."}. A request's "id" (any JSON value) is echoed in its
// reply, so a client may pipeline requests. Motion commands (goal, pause, resume, stop,
// relocalize) are refused unless the peer is allowed them; the backend is then not called.
//
// Used on the status thread only, like the backend it calls.

#include <cstddef>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/status/backend.hpp"

namespace cmn::status {

class RequestHandler {
 public:
  explicit RequestHandler(StatusBackend& backend) : backend_(backend) {}

  // Never throws for any input: a bad request, or a backend that throws, becomes an error reply.
  nlohmann::json handle(std::string_view line, bool motion_allowed);

  // The reply to a line over `max_bytes` (which was discarded unread).
  static nlohmann::json too_long_reply(std::size_t max_bytes);

 private:
  nlohmann::json dispatch(const nlohmann::json& request, bool motion_allowed);

  StatusBackend& backend_;
};

nlohmann::json error_reply(const std::string& why);

}  // namespace cmn::status
