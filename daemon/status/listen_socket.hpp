#pragma once
// The status server's listening Unix socket: either the one systemd passes by socket activation
// (LISTEN_FDS, see systemd/cmnd.socket), or one bound here at the configured path with mode 0660
// and the configured group. Binding refuses a path where another server is listening and replaces
// a stale socket file left by a crash; it never creates the directory (systemd's RuntimeDirectory=
// does, with the right owner), so a missing directory is an error that names it.
//
// Opened and closed on the thread that constructs the StatusServer (configure time).

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <stdexcept>

namespace cmn::status {

struct StatusSocketError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ListenParams {
  std::filesystem::path path;     // where to bind when not socket-activated
  std::optional<gid_t> group;     // chown the socket file to this group (none: keep ours)
  mode_t mode = 0660;             // of the socket file
  bool accept_activation = true;  // use a socket passed by systemd when there is one
  int backlog = 64;
};

class ListenSocket {
 public:
  // Throws StatusSocketError naming the path and the reason.
  static ListenSocket open(const ListenParams& params);

  ListenSocket(ListenSocket&& other) noexcept;
  ListenSocket& operator=(ListenSocket&& other) noexcept;
  ListenSocket(const ListenSocket&) = delete;
  ListenSocket& operator=(const ListenSocket&) = delete;
  // Closes the socket; removes the socket file if it was bound here and is still ours.
  ~ListenSocket();

  int fd() const { return fd_; }          // non-blocking, close-on-exec
  bool activated() const { return activated_; }
  // The bound path, or the configured one when activated (for messages).
  const std::filesystem::path& path() const { return path_; }

 private:
  ListenSocket() = default;
  void close_and_unlink();

  int fd_ = -1;
  bool activated_ = false;
  std::filesystem::path path_;
  // Identity of the file bound here, so that a newer server's socket at the same path survives.
  dev_t dev_ = 0;
  ino_t ino_ = 0;
};

}  // namespace cmn::status
