#pragma once
// systemd's service notification (sd_notify(3)): one datagram per message to $NOTIFY_SOCKET.
//
// Written here rather than wrapping libsystemd's sd_notify: the target is injected (tests point
// it at their own socket without touching the process environment, which other threads may be
// reading), the socket is opened once instead of on every watchdog ping, and every send is
// non-blocking, so a stalled service manager cannot stall the supervisor. The protocol is small
// and documented as stable: "VAR=value" lines in one AF_UNIX datagram; an address starting with
// '@' is in the abstract namespace.
//
// Threads: after construction nothing changes, so any thread may send (the main thread says
// READY / STOPPING, the supervisor pings).

#include <sys/socket.h>
#include <sys/un.h>

#include <string>
#include <string_view>

namespace cmn {

class Notifier {
 public:
  // From $NOTIFY_SOCKET; disabled (every call a successful no-op) when it is unset or empty.
  static Notifier from_environment();

  // `address`: a filesystem path ("/run/systemd/notify"), an abstract name ("@name"), or ""
  // for a disabled notifier. An address that cannot be used (too long, not '/' or '@') also
  // gives a disabled notifier; disabled_reason() says why.
  explicit Notifier(std::string_view address);
  ~Notifier();
  Notifier(Notifier&& other) noexcept;
  Notifier& operator=(Notifier&&) = delete;
  Notifier(const Notifier&) = delete;
  Notifier& operator=(const Notifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  const std::string& disabled_reason() const { return disabled_reason_; }

  // Each returns false only when a send was attempted and failed (errno is left set).
  bool ready() const { return send("READY=1"); }
  bool watchdog() const { return send("WATCHDOG=1"); }
  bool stopping() const { return send("STOPPING=1"); }
  // STATUS=line; newlines become spaces, since a newline would start another assignment (a status
  // text could otherwise say READY=1).
  bool status(std::string_view line) const;
  // A raw message, one or more "VAR=value" lines.
  bool send(std::string_view message) const;

 private:
  int fd_ = -1;
  sockaddr_un address_{};
  socklen_t address_length_ = 0;
  std::string disabled_reason_;
};

}  // namespace cmn
