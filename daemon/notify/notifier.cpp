#include "daemon/notify/notifier.hpp"

#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace cmn {

Notifier Notifier::from_environment() {
  const char* address = std::getenv("NOTIFY_SOCKET");
  return Notifier(address == nullptr ? std::string_view() : std::string_view(address));
}

Notifier::Notifier(std::string_view address) {
  if (address.empty()) {
    disabled_reason_ = "NOTIFY_SOCKET is not set";
    return;
  }
  if (address.front() != '/' && address.front() != '@') {
    disabled_reason_ = "NOTIFY_SOCKET '" + std::string(address) + "' is neither a path nor an @abstract name";
    return;
  }
  if (address.size() > sizeof(address_.sun_path) - 1) {
    disabled_reason_ = "NOTIFY_SOCKET is longer than a Unix socket address";
    return;
  }
  address_.sun_family = AF_UNIX;
  std::memcpy(address_.sun_path, address.data(), address.size());
  // An abstract name is the bytes after a leading NUL, exactly as long as given (no terminator).
  if (address.front() == '@') address_.sun_path[0] = '\0';
  address_length_ = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address.size() +
                                           (address.front() == '/' ? 1 : 0));
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) disabled_reason_ = std::string("socket(AF_UNIX, SOCK_DGRAM): ") + std::strerror(errno);
}

Notifier::~Notifier() {
  if (fd_ >= 0) ::close(fd_);
}

Notifier::Notifier(Notifier&& other) noexcept
    : fd_(other.fd_),
      address_(other.address_),
      address_length_(other.address_length_),
      disabled_reason_(std::move(other.disabled_reason_)) {
  other.fd_ = -1;
}

bool Notifier::status(std::string_view line) const {
  std::string message = "STATUS=";
  for (char ch : line) message += (ch == '\n' || ch == '\r') ? ' ' : ch;
  return send(message);
}

bool Notifier::send(std::string_view message) const {
  if (fd_ < 0) return true;
  const ssize_t sent = ::sendto(fd_, message.data(), message.size(), MSG_NOSIGNAL,
                                reinterpret_cast<const sockaddr*>(&address_), address_length_);
  return sent == static_cast<ssize_t>(message.size());
}

}  // namespace cmn
