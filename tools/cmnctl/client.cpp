#include "tools/cmnctl/client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

namespace cmn::ctl {

namespace {

constexpr std::size_t kMaxReplyBytes = 256u << 20;  // a snapshot of the largest map fits

}  // namespace

StatusClient::StatusClient(std::filesystem::path socket_path, double reply_timeout_s)
    : path_(std::move(socket_path)), timeout_s_(reply_timeout_s) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::string p = path_.string();
  if (p.size() >= sizeof addr.sun_path) throw DaemonError("cannot connect to " + p + ": path too long for a socket");
  std::memcpy(addr.sun_path, p.c_str(), p.size() + 1);
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw DaemonError("cannot create a socket: " + std::string(std::strerror(errno)));
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw DaemonError("cannot connect to " + p + ": " + std::strerror(err) + " (is cmnd running?)");
  }
}

StatusClient::~StatusClient() {
  if (fd_ >= 0) ::close(fd_);
}

void StatusClient::fail(const std::string& why) const { throw DaemonError(path_.string() + ": " + why); }

void StatusClient::send_line(const std::string& line) {
  std::size_t sent = 0;
  while (sent < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(std::string("sending the request: ") + std::strerror(errno));
    sent += static_cast<std::size_t>(n);
  }
}

std::string StatusClient::read_line() {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s_));
  char buf[65536];
  while (true) {
    const std::size_t nl = pending_.find('\n');
    if (nl != std::string::npos) {
      std::string line = pending_.substr(0, nl);
      pending_.erase(0, nl + 1);
      return line;
    }
    if (pending_.size() > kMaxReplyBytes) fail("reply over " + std::to_string(kMaxReplyBytes) + " bytes");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) fail("no reply within " + std::to_string(static_cast<int>(std::lround(timeout_s_))) + " s");
    pollfd pfd{fd_, POLLIN, 0};
    const int rc = ::poll(&pfd, 1, static_cast<int>(left));
    if (rc < 0 && errno == EINTR) continue;
    if (rc < 0) fail(std::string("poll: ") + std::strerror(errno));
    if (rc == 0) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(std::string("reading the reply: ") + std::strerror(errno));
    if (n == 0) fail("the daemon closed the connection before replying");
    pending_.append(buf, static_cast<std::size_t>(n));
  }
}

nlohmann::json StatusClient::call(const nlohmann::json& request) {
  send_line(request.dump() + "\n");
  const std::string line = read_line();
  nlohmann::json reply = nlohmann::json::parse(line, nullptr, false);
  if (reply.is_discarded() || !reply.is_object()) fail("the reply is not a JSON object");
  const auto ok = reply.find("ok");
  if (ok == reply.end() || !ok->is_boolean()) fail("the reply has no \"ok\" field");
  if (!ok->get<bool>()) {
    const auto err = reply.find("error");
    fail(err != reply.end() && err->is_string() ? err->get<std::string>() : "request failed, no reason given");
  }
  return reply;
}

}  // namespace cmn::ctl
