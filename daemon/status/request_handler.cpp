#include "daemon/status/request_handler.hpp"

#include <filesystem>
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

const json* optional_string(const json& request, const char* name) {
  const auto it = request.find(name);
  if (it == request.end()) return nullptr;
  if (!it->is_string()) throw BadRequest(std::string("field \"") + name + "\" must be a string");
  return &*it;
}

bool is_motion(const std::string& cmd) {
  return cmd == "goal" || cmd == "pause" || cmd == "resume" || cmd == "stop" || cmd == "relocalize";
}

json snapshot_to_file(const StatusSnapshot& s, const std::string& path) {
  // cmnd's working directory means nothing to the client; only an absolute path is unambiguous.
  if (!std::filesystem::path(path).is_absolute())
    throw BadRequest("snapshot path must be absolute, got \"" + path + "\"");
  write_snapshot_png(path, s);
  return {{"ok", true}, {"path", path}};
}

json snapshot_inline(const StatusSnapshot& s) {
  const std::vector<std::uint8_t> png = encode_snapshot_png(s);
  return {{"ok", true}, {"png_base64", base64_encode(png)}, {"bytes", png.size()}};
}

json parse(std::string_view line) {
  try {
    return json::parse(line);
  } catch (const json::parse_error& e) {
    throw BadRequest("malformed JSON at byte " + std::to_string(e.byte));
  }
}

}  // namespace

json error_reply(const std::string& why) { return {{"ok", false}, {"error", why}}; }

json RequestHandler::too_long_reply(std::size_t max_bytes) {
  return error_reply("request line over " + std::to_string(max_bytes) + " bytes, discarded");
}

json RequestHandler::dispatch(const json& request, bool motion_allowed) {
  const auto cmd_it = request.find("cmd");
  if (cmd_it == request.end() || !cmd_it->is_string()) throw BadRequest("missing string field \"cmd\"");
  const std::string& cmd = cmd_it->get_ref<const std::string&>();
  if (is_motion(cmd) && !motion_allowed)
    throw BadRequest("permission denied: \"" + cmd + "\" needs root or the daemon's group");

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
  if (cmd == "stop") return command_reply(backend_.stop());
  if (cmd == "relocalize") return command_reply(backend_.relocalize());
  if (cmd == "metrics") return {{"ok", true}, {"metrics", backend_.metrics()}};
  if (cmd == "snapshot") {
    const json* path = optional_string(request, "path");
    const StatusSnapshot s = backend_.snapshot();
    return path ? snapshot_to_file(s, path->get<std::string>()) : snapshot_inline(s);
  }
  throw BadRequest("unknown command \"" + cmd + "\" (known: " + kKnownCommands + ")");
}

json RequestHandler::handle(std::string_view line, bool motion_allowed) {
  json request;
  json reply;
  try {
    request = parse(line);
    if (!request.is_object()) throw BadRequest("a request must be a JSON object");
    reply = dispatch(request, motion_allowed);
  } catch (const BadRequest& e) {
    reply = error_reply(e.what());
  } catch (const std::exception& e) {
    // The renderer's and the backend's own failures (no map yet, unwritable path, ...).
    reply = error_reply(e.what());
  } catch (...) {
    reply = error_reply("internal error");
  }
  if (request.is_object() && request.contains("id")) reply["id"] = request["id"];
  return reply;
}

}  // namespace cmn::status
