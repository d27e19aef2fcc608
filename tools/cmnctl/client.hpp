#pragma once
// One connection to cmnd's status socket: send a request object, read its reply line
// (docs/DESIGN.md §6.4). Blocking, with a reply timeout, for a command-line client.

#include <filesystem>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace cmn::ctl {

// The daemon could not be reached or answered ok:false: exit 1. what() names the socket path.
struct DaemonError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class StatusClient {
 public:
  // Connects now. Throws DaemonError ("cannot connect to PATH: reason (is cmnd running?)").
  StatusClient(std::filesystem::path socket_path, double reply_timeout_s);
  ~StatusClient();
  StatusClient(const StatusClient&) = delete;
  StatusClient& operator=(const StatusClient&) = delete;

  // Sends `request` and returns the reply object. Throws DaemonError when the connection fails,
  // no reply comes within the timeout, the reply is not JSON, or it says ok:false (its error).
  nlohmann::json call(const nlohmann::json& request);

 private:
  [[noreturn]] void fail(const std::string& why) const;
  void send_line(const std::string& line);
  std::string read_line();

  std::filesystem::path path_;
  double timeout_s_;
  int fd_ = -1;
  std::string pending_;  // bytes read past the last reply line
};

}  // namespace cmn::ctl
