#pragma once
// A test-owned stand-in for systemd's notification socket: an AF_UNIX datagram socket bound at a
// path (or an abstract name) that collects what a Notifier sends.

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>

namespace cmn::testing {

class NotifySocket {
 public:
  // `address`: a path, or "@name" for the abstract namespace (no file).
  explicit NotifySocket(const std::string& address) : address_(address) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("socket failed");
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    if (address.size() >= sizeof a.sun_path) throw std::runtime_error("address too long: " + address);
    std::memcpy(a.sun_path, address.data(), address.size());
    const bool abstract = address.front() == '@';
    if (abstract) a.sun_path[0] = '\0';
    const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address.size() + (abstract ? 0 : 1));
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), len) != 0)
      throw std::runtime_error("bind failed for " + address + ": " + std::strerror(errno));
  }
  ~NotifySocket() {
    ::close(fd_);
    if (address_.front() == '/') ::unlink(address_.c_str());
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  const std::string& address() const { return address_; }

  // The next datagram, or nothing if none arrives within `timeout` (a failure guard, not a
  // measurement: a slow machine only makes tests wait longer).
  std::optional<std::string> receive(std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) != 1) return std::nullopt;
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }
  // A datagram already waiting, without blocking.
  std::optional<std::string> pending() { return receive(std::chrono::milliseconds(0)); }

 private:
  std::string address_;
  int fd_ = -1;
};

}  // namespace cmn::testing
