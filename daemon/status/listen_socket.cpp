#include "daemon/status/listen_socket.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

namespace cmn::status {

namespace {

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& why) {
  throw StatusSocketError("status socket " + path.string() + ": " + why);
}

std::string errno_text(int err) { return std::strerror(err); }

sockaddr_un address_of(const std::filesystem::path& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::string s = path.string();
  if (s.empty()) fail(path, "no path configured");
  if (s.size() >= sizeof addr.sun_path)
    fail(path, "path is " + std::to_string(s.size()) + " bytes, over the " + std::to_string(sizeof addr.sun_path - 1) +
                   " a Unix socket allows");
  std::memcpy(addr.sun_path, s.c_str(), s.size() + 1);
  return addr;
}

const sockaddr* as_sockaddr(const sockaddr_un& a) { return reinterpret_cast<const sockaddr*>(&a); }

int new_socket(const std::filesystem::path& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) fail(path, "socket(): " + errno_text(errno));
  return fd;
}

// True when a server accepts (or queues) connections on `path` now.
bool someone_listens(const std::filesystem::path& path, const sockaddr_un& addr) {
  const int fd = new_socket(path);
  const int rc = ::connect(fd, as_sockaddr(addr), sizeof addr);
  const int err = errno;
  ::close(fd);
  if (rc == 0 || err == EAGAIN || err == EINPROGRESS) return true;
  if (err == ECONNREFUSED || err == ENOENT) return false;
  fail(path, "cannot tell whether a server listens there: " + errno_text(err));
}

void check_directory(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.parent_path().empty() ? "." : path.parent_path();
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0) fail(path, "directory " + dir.string() + ": " + errno_text(errno));
  if (!S_ISDIR(st.st_mode)) fail(path, dir.string() + " is not a directory");
}

// Removes a socket file that nobody listens on; refuses a live server and anything not a socket.
void clear_stale(const std::filesystem::path& path, const sockaddr_un& addr) {
  struct stat st{};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    fail(path, errno_text(errno));
  }
  if (!S_ISSOCK(st.st_mode)) fail(path, "exists and is not a socket; not replacing it");
  if (someone_listens(path, addr)) fail(path, "another server is listening there (is cmnd already running?)");
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) fail(path, "cannot remove the stale socket: " + errno_text(errno));
}

// The socket passed by systemd, or -1 when there is none. LISTEN_* are removed from the
// environment so that children do not take the socket for theirs.
int activated_fd(const std::filesystem::path& path) {
  const int n = ::sd_listen_fds(1);
  if (n < 0) fail(path, "sd_listen_fds: " + errno_text(-n));
  if (n == 0) return -1;
  if (n > 1) fail(path, "systemd passed " + std::to_string(n) + " sockets; cmnd takes exactly one");
  const int fd = SD_LISTEN_FDS_START;
  if (::sd_is_socket_unix(fd, SOCK_STREAM, 1, nullptr, 0) <= 0)
    fail(path, "the socket systemd passed is not a listening Unix stream socket");
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) != 0 || ::fcntl(fd, F_SETFD, FD_CLOEXEC) != 0)
    fail(path, "cannot make the passed socket non-blocking: " + errno_text(errno));
  return fd;
}

}  // namespace

ListenSocket ListenSocket::open(const ListenParams& params) {
  ListenSocket s;
  s.path_ = params.path;
  if (params.accept_activation) {
    s.fd_ = activated_fd(params.path);
    if (s.fd_ >= 0) {
      s.activated_ = true;
      return s;
    }
  }
  const sockaddr_un addr = address_of(params.path);
  check_directory(params.path);
  clear_stale(params.path, addr);
  s.fd_ = new_socket(params.path);
  if (::bind(s.fd_, as_sockaddr(addr), sizeof addr) != 0) fail(params.path, "bind: " + errno_text(errno));
  struct stat st{};
  if (::lstat(params.path.c_str(), &st) == 0) s.dev_ = st.st_dev, s.ino_ = st.st_ino;
  // Between bind and listen nobody can connect, so mode and group are right before anyone can.
  if (::chmod(params.path.c_str(), params.mode) != 0) fail(params.path, "chmod: " + errno_text(errno));
  if (params.group && ::chown(params.path.c_str(), static_cast<uid_t>(-1), *params.group) != 0)
    fail(params.path, "chown to group " + std::to_string(*params.group) + ": " + errno_text(errno));
  if (::listen(s.fd_, params.backlog) != 0) fail(params.path, "listen: " + errno_text(errno));
  return s;
}

ListenSocket::ListenSocket(ListenSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      activated_(other.activated_),
      path_(std::move(other.path_)),
      dev_(other.dev_),
      ino_(other.ino_) {}

ListenSocket& ListenSocket::operator=(ListenSocket&& other) noexcept {
  if (this != &other) {
    close_and_unlink();
    fd_ = std::exchange(other.fd_, -1);
    activated_ = other.activated_;
    path_ = std::move(other.path_);
    dev_ = other.dev_;
    ino_ = other.ino_;
  }
  return *this;
}

ListenSocket::~ListenSocket() { close_and_unlink(); }

void ListenSocket::close_and_unlink() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  if (activated_ || ino_ == 0) return;
  struct stat st{};
  if (::lstat(path_.c_str(), &st) == 0 && st.st_dev == dev_ && st.st_ino == ino_) ::unlink(path_.c_str());
}

}  // namespace cmn::status
