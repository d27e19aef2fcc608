#include "daemon/status/server.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <list>
#include <stdexcept>
#include <vector>

#include "daemon/status/line_reader.hpp"
#include "daemon/status/peer_credentials.hpp"
#include "daemon/status/request_handler.hpp"

namespace cmn::status {

namespace {

constexpr std::size_t kReadChunkBytes = 64 * 1024;
constexpr int kMaxReadsPerWake = 4;  // then the other clients get their turn

std::optional<gid_t> resolve_group(const std::string& name) {
  if (name.empty()) return std::nullopt;
  const std::optional<gid_t> gid = lookup_group(name);
  if (!gid) throw StatusSocketError("status socket: no such group \"" + name + "\"");
  return gid;
}

ListenParams with_group(ListenParams p, std::optional<gid_t> group) {
  p.group = group;
  return p;
}

std::string reply_line(const nlohmann::json& reply) {
  // Replace, not throw, on invalid UTF-8: a reply must always go out.
  return reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

// Best effort on a socket we are about to close.
void send_now(int fd, const std::string& line) { (void)::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT); }

struct Client {
  Client(int f, std::size_t max_line, bool motion) : fd(f), reader(max_line), motion_allowed(motion) {}
  int fd;
  LineReader reader;
  bool motion_allowed;
  std::string out;          // unsent reply bytes from out_offset on
  std::size_t out_offset = 0;
  bool read_closed = false;  // the peer sent EOF: flush, then close
  bool dead = false;         // close at the end of this wake-up

  std::size_t unsent() const { return out.size() - out_offset; }
};

}  // namespace

// Everything the status thread owns; built and destroyed on that thread.
struct StatusServer::Loop {
  explicit Loop(StatusServer& s) : server(s), handler(s.backend_), policy(s.group_, ::geteuid()) {}
  ~Loop() {
    for (Client& c : clients) ::close(c.fd);
  }

  StatusServer& server;
  RequestHandler handler;
  MotionPolicy policy;
  std::list<Client> clients;  // stable addresses while pollfds refer to them by position
  std::vector<pollfd> pollfds;
  std::vector<ReadLine> lines;
  std::array<char, kReadChunkBytes> chunk{};

  void build_pollfds() {
    pollfds.clear();
    pollfds.push_back({server.wake_fd_, POLLIN, 0});
    pollfds.push_back({server.socket_.fd(), POLLIN, 0});
    for (const Client& c : clients) {
      short events = c.read_closed ? 0 : POLLIN;
      if (c.unsent() > 0) events = static_cast<short>(events | POLLOUT);
      pollfds.push_back({c.fd, events, 0});
    }
  }

  void accept_all() {
    while (true) {
      const int fd = ::accept4(server.socket_.fd(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;  // EAGAIN, or a connection that vanished: nothing to do either way
      if (clients.size() >= server.params_.max_clients) {
        server.counters_.refused_full.fetch_add(1, std::memory_order_relaxed);
        send_now(fd, reply_line(error_reply("too many clients (" + std::to_string(server.params_.max_clients) +
                                            " connected); try again later")));
        ::close(fd);
        continue;
      }
      const std::optional<PeerCredentials> peer = peer_credentials(fd);
      clients.emplace_back(fd, server.params_.max_request_bytes, peer && policy.allows(*peer));
      server.counters_.accepted.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void flush(Client& c) {
    while (c.unsent() > 0) {
      const ssize_t n = ::send(c.fd, c.out.data() + c.out_offset, c.unsent(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return;
        if (errno == EINTR) continue;
        c.dead = true;
        return;
      }
      c.out_offset += static_cast<std::size_t>(n);
    }
    c.out.clear();
    c.out_offset = 0;
  }

  void queue_reply(Client& c, const nlohmann::json& reply) {
    server.counters_.requests.fetch_add(1, std::memory_order_relaxed);
    if (c.dead) return;
    if (c.unsent() > server.params_.max_output_bytes) {
      c.dead = true;
      server.counters_.dropped_slow.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (c.out_offset > 0 && c.out_offset == c.out.size()) c.out.clear(), c.out_offset = 0;
    c.out += reply_line(reply);
    flush(c);
  }

  void answer_lines(Client& c) {
    for (const ReadLine& line : lines) {
      if (c.dead) break;  // a dropped client's remaining requests are not carried out
      if (line.too_long) {
        queue_reply(c, RequestHandler::too_long_reply(server.params_.max_request_bytes));
      } else if (line.text.find_first_not_of(" \t") != std::string::npos) {
        queue_reply(c, handler.handle(line.text, c.motion_allowed));
      }  // blank lines are ignored: no request, no reply
    }
    lines.clear();
  }

  void read_from(Client& c) {
    for (int i = 0; i < kMaxReadsPerWake && !c.dead && !c.read_closed; ++i) {
      const ssize_t n = ::recv(c.fd, chunk.data(), chunk.size(), MSG_DONTWAIT);
      if (n == 0) {
        c.read_closed = true;  // an unfinished last line is dropped with the connection
      } else if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return;
        if (errno == EINTR) continue;
        c.dead = true;
      } else {
        c.reader.feed(std::string_view(chunk.data(), static_cast<std::size_t>(n)), lines);
        answer_lines(c);
      }
    }
  }

  void serve(Client& c, short revents) {
    if (revents & POLLOUT) flush(c);
    if (revents & (POLLIN | POLLHUP | POLLERR)) read_from(c);
    if ((revents & POLLERR) && !(revents & POLLIN)) c.dead = true;
    // Both directions closed: nothing more can be sent, and POLLHUP would wake poll forever.
    if ((revents & POLLHUP) && c.read_closed) c.dead = true;
    if (c.read_closed && c.unsent() == 0) c.dead = true;
  }

  void reap() {
    for (auto it = clients.begin(); it != clients.end();) {
      if (it->dead) {
        ::close(it->fd);
        it = clients.erase(it);
      } else {
        ++it;
      }
    }
  }

  // Returns false when stop() asked the thread to end.
  bool wake_once() {
    build_pollfds();
    const int rc = ::poll(pollfds.data(), pollfds.size(), -1);
    if (rc < 0) return errno == EINTR;
    if (pollfds[0].revents != 0) return false;
    if (pollfds[1].revents & POLLIN) accept_all();
    std::size_t i = 2;
    for (auto it = clients.begin(); it != clients.end() && i < pollfds.size(); ++it, ++i)
      if (pollfds[i].revents != 0) serve(*it, pollfds[i].revents);
    reap();
    return true;
  }
};

StatusServer::StatusServer(StatusServerParams params, StatusBackend& backend)
    : params_(std::move(params)),
      backend_(backend),
      group_(resolve_group(params_.group)),
      socket_(ListenSocket::open(with_group(params_.listen, group_))) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw StatusSocketError(std::string("status server: eventfd: ") + std::strerror(errno));
}

StatusServer::~StatusServer() {
  stop();
  ::close(wake_fd_);
}

void StatusServer::start() {
  if (started_) throw std::logic_error("StatusServer::start called twice");
  started_ = true;
  thread_ = std::thread([this] { run(); });
}

void StatusServer::stop() {
  if (!thread_.joinable()) return;
  const std::uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
  thread_.join();
}

void StatusServer::run() {
  Loop loop(*this);
  while (loop.wake_once()) {
  }
}

const std::filesystem::path& StatusServer::path() const { return socket_.path(); }
bool StatusServer::activated() const { return socket_.activated(); }

StatusServerCounters StatusServer::counters() const {
  return {counters_.accepted.load(std::memory_order_relaxed), counters_.refused_full.load(std::memory_order_relaxed),
          counters_.dropped_slow.load(std::memory_order_relaxed), counters_.requests.load(std::memory_order_relaxed)};
}

}  // namespace cmn::status
