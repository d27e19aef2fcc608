#include "daemon/status/request_handler.hpp"

#include <limits>
#include <stdexcept>
#include <string>

#include "daemon/status/base64.hpp"
#include "daemon/status/snapshot_png.hpp"

namespace cmn::status {

namespace {

using nlohmann::json;

constexpr const char* kKnownCommands = "status, goal, pause, resume, stop, relocalize, metrics, snapshot";

// A request that cannot be served as asked: becomes {"ok": false, "error": what()}.
struct BadRequest : std::runtime_error {
  using std::runtime_error::runtime_error;
};

json ok_reply() { return {{"ok", true}}; }

json command_reply(const CommandResult& r) { return r.ok ? ok_reply() : error_reply(r.error); }

int int_field(const json& request, const char* name) {
  const auto it = request.find(name);
  if (it == request.end()) throw BadRequest(std::string("missing field \"") + name + "\" (an integer)");
  if (!it->is_number_integer()) throw BadRequest(std::string("field \"") + name + "\" must be an integer");
  const auto v = it->get<std::int64_t>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    throw BadRequest(std::string("field \"") + name + "\" is out of range");
  return static_cast<int>(v);
}

bool optional_bool(const json& request, const char* name) {
  const auto it = request.find(name);
  if (it == request.end()) return false;
  if (!it->is_boolean()) throw BadRequest(std::string("field \"") + name + "\" must be true or false");
  return it->get<bool>();
}

bool is_motion(const std::string& cmd) {
  return cmd == "goal" || cmd == "pause" || cmd == "resume" || cmd == "stop" || cmd == "relocalize";
}

json snapshot_inline(const StatusSnapshot& s) {
  const std::vector<std::uint8_t> png = encode_snapshot_png(s);
  return {{"ok", true}, {"png_base64", base64_encode(png)}, {"bytes", png.size()}};
}

json parse(std::string_view line) {
  // The depth check runs as the parser opens each object or array, so a deep request is refused
  // before it is built.
  const json::parser_callback_t shallow = [](int depth, json::parse_event_t event, json&) {
    if ((event == json::parse_event_t::object_start || event == json::parse_event_t::array_start) &&
        depth >= RequestHandler::kMaxDepth)
      throw BadRequest("request nested deeper than " + std::to_string(RequestHandler::kMaxDepth) + " levels");
    return true;
  };
  try {
    return json::parse(line, shallow);
  } catch (const json::parse_error& e) {
    throw BadRequest("malformed JSON at byte " + std::to_string(e.byte));
  }
}

bool scalar_id(const json& id) {
  if (id.is_string()) return id.get_ref<const std::string&>().size() <= RequestHandler::kMaxIdBytes;
  return id.is_number() || id.is_boolean() || id.is_null();
}

// The id to echo, checked before the request is carried out.
std::optional<json> echoed_id(const json& request) {
  const auto it = request.find("id");
  if (it == request.end()) return std::nullopt;
  if (!scalar_id(*it))
    throw BadRequest("field \"id\" must be a string of up to " + std::to_string(RequestHandler::kMaxIdBytes) +
                     " bytes, a number, true, false or null");
  return *it;
}

json snapshot_reply(StatusBackend& backend, const json& request, const RequestContext& context) {
  if (request.contains("path"))
    throw BadRequest("snapshot takes no \"path\": cmnd writes no file a client names; the PNG comes inline "
                     "as base64 (cmnctl snapshot OUT.png writes it where you are)");
  if (context.admit_snapshot)
    if (std::optional<std::string> refused = context.admit_snapshot()) throw BadRequest(*refused);
  return snapshot_inline(backend.snapshot());
}

}  // namespace

json error_reply(const std::string& why) { return {{"ok", false}, {"error", why}}; }

json RequestHandler::too_long_reply(std::size_t max_bytes) {
  return error_reply("request line over " + std::to_string(max_bytes) + " bytes, discarded");
}

json RequestHandler::dispatch(const json& request, const RequestContext& context) {
  const auto cmd_it = request.find("cmd");
  if (cmd_it == request.end() || !cmd_it->is_string()) throw BadRequest("missing string field \"cmd\"");
  const std::string& cmd = cmd_it->get_ref<const std::string&>();
  if (is_motion(cmd) && !context.motion_allowed)
    throw BadRequest("permission denied: \"" + cmd + "\" needs root, the daemon's user or its status.group");

  if (cmd == "status") {
    const bool belief = optional_bool(request, "belief");
    return {{"ok", true}, {"status", to_json(backend_.snapshot(), belief)}};
  }
  if (cmd == "goal") {
    const int row = int_field(request, "row"), col = int_field(request, "col");
    const CommandResult r = backend_.set_goal(row, col);
    if (!r.ok) return error_reply(r.error);
    return {{"ok", true}, {"goal", {{"row", row}, {"col", col}}}};
  }
  if (cmd == "pause") return command_reply(backend_.pause());
  if (cmd == "resume") return command_reply(backend_.resume());
  if (cmd == "stop") return command_reply(context.stop_carried_out ? CommandResult::success() : backend_.stop());
  if (cmd == "relocalize") return command_reply(backend_.relocalize());
  if (cmd == "metrics") return {{"ok", true}, {"metrics", backend_.metrics()}};
  if (cmd == "snapshot") return snapshot_reply(backend_, request, context);
  throw BadRequest("unknown command \"" + cmd + "\" (known: " + kKnownCommands + ")");
}

json RequestHandler::handle(std::string_view line, const RequestContext& context) {
  std::optional<json> id;
  json reply;
  try {
    const json request = parse(line);
    if (!request.is_object()) throw BadRequest("a request must be a JSON object");
    id = echoed_id(request);
    reply = dispatch(request, context);
  } catch (const BadRequest& e) {
    reply = error_reply(e.what());
  } catch (const std::exception& e) {
    // The renderer's and the backend's own failures (no map yet, ...).
    reply = error_reply(e.what());
  } catch (...) {
    reply = error_reply("internal error");
  }
  if (id) reply["id"] = std::move(*id);
  return reply;
}

}  // namespace cmn::status
