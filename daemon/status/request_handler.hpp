#pragma once
// The status protocol (docs/DESIGN.md §6.4): one request line in, one reply object out.
//
//   {"cmd": "status", "belief": false}         -> {"ok": true, "status": {...to_json(snapshot)...}}
//   {"cmd": "goal", "row": 3, "col": 7}        -> {"ok": true, "goal": {"row": 3, "col": 7}}
//   {"cmd": "pause"|"resume"|"stop"|"relocalize"} -> {"ok": true}
//   {"cmd": "metrics"}                          -> {"ok": true, "metrics": {...}}
//   {"cmd": "snapshot"}                         -> {"ok": true, "png_base64": "...", "bytes": N}
// Any failure: {"ok": false, "error": "..."}. A request's "id" is echoed in its reply, so a client
// may pipeline requests; only a scalar id is (a string of up to kMaxIdBytes, a number, true, false
// or null): any other id refuses the request, which is then not carried out. A request nested
// deeper than kMaxDepth is refused before it is built, so no reply or copy recurses deeply.
// `snapshot` with a "path" is refused: cmnd never writes a file a client names (any peer that can
// connect could otherwise create or replace files the daemon may write); the client writes it.
// Motion commands (goal, pause, resume, stop, relocalize) are refused unless the peer is allowed
// them, and snapshots when the server's rate cap says so; the backend is then not called.
//
// Used on the status thread only, like the backend it calls.

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/status/backend.hpp"

namespace cmn::status {

// What the server knows of the connection a request came on.
struct RequestContext {
  bool motion_allowed = false;
  // The server already carried this request's stop out ahead of its turn: answer it without
  // calling the backend again.
  bool stop_carried_out = false;
  // Asked once per snapshot request, before the PNG is drawn: an error text refuses it (the rate
  // cap), nullopt admits it. Empty: every snapshot is admitted.
  std::function<std::optional<std::string>()> admit_snapshot;
};

class RequestHandler {
 public:
  static constexpr std::size_t kMaxIdBytes = 256;
  static constexpr int kMaxDepth = 32;  // nesting levels below the request object

  explicit RequestHandler(StatusBackend& backend) : backend_(backend) {}

  // Never throws for any input: a bad request, or a backend that throws, becomes an error reply.
  nlohmann::json handle(std::string_view line, const RequestContext& context);

  // The reply to a line over `max_bytes` (which was discarded unread).
  static nlohmann::json too_long_reply(std::size_t max_bytes);

 private:
  nlohmann::json dispatch(const nlohmann::json& request, const RequestContext& context);

  StatusBackend& backend_;
};

nlohmann::json error_reply(const std::string& why);

}  // namespace cmn::status
