#include "daemon/status/server.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <list>
#include <stdexcept>
#include <vector>

#include "daemon/status/client_connection.hpp"
#include "daemon/status/peer_credentials.hpp"
#include "daemon/status/request_handler.hpp"

namespace cmn::status {

namespace {

using Clock = ClientConnection::Clock;

// Small enough that one client's chunk of tiny pipelined lines stays a small vector.
constexpr std::size_t kReadChunkBytes = 16 * 1024;

void warn(const StatusServerParams& p, const std::string& line) {
  if (p.on_warning) p.on_warning(line);
  else std::fprintf(stderr, "cmnd: warning: %s\n", line.c_str());
}

std::string missing_group_warning(const std::string& name) {
  return "status socket: no group \"" + name + "\" on this machine, so only root and this user (uid " +
         std::to_string(::geteuid()) + ") may send motion commands; to let a group drive the robot: groupadd " +
         name + " (installing the cmn package does it) and restart, or set status.group: \"\" for owner-only";
}

// Owner-only (nullopt) for an empty name, and, with a warning, for a name this machine lacks.
std::optional<gid_t> resolve_group(const StatusServerParams& p) {
  if (p.group.empty()) return std::nullopt;
  if (const std::optional<gid_t> gid = lookup_group(p.group)) return gid;
  warn(p, missing_group_warning(p.group));
  return std::nullopt;
}

const StatusServerParams& validated(const StatusServerParams& p) {
  if (!(std::isfinite(p.idle_timeout_s) && p.idle_timeout_s > 0.0))
    throw std::invalid_argument("status server: idle_timeout_s must be a number > 0");
  if (p.max_requests_per_wake == 0) throw std::invalid_argument("status server: max_requests_per_wake must be >= 1");
  (void)TokenBucket(p.snapshots_per_client, Clock::now());  // throws for a bad cap
  (void)TokenBucket(p.snapshots_total, Clock::now());
  return p;
}

ListenParams with_group(ListenParams p, std::optional<gid_t> group) {
  p.group = group;
  return p;
}

// A short line that parses as {"cmd": "stop", ...}. Long lines are never a stop worth looking
// ahead for (and are not parsed twice).
bool is_stop_request(const ReadLine& line) {
  constexpr std::size_t kMaxStopLineBytes = 256;
  if (line.too_long || line.text.size() > kMaxStopLineBytes || line.text.find("stop") == std::string::npos) return false;
  const nlohmann::json j = nlohmann::json::parse(line.text, nullptr, false);
  if (!j.is_object()) return false;
  const auto cmd = j.find("cmd");
  return cmd != j.end() && cmd->is_string() && cmd->get<std::string>() == "stop";
}

std::string reply_line(const nlohmann::json& reply) {
  // Replace, not throw, on invalid UTF-8: a reply must always go out.
  return reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

// Best effort on a socket we are about to close.
void send_now(int fd, const std::string& line) { (void)::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT); }

std::string rate_text(const RateCap& cap, const char* whose) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "at most %.3g per second %s (%.0f at once); try again shortly", cap.rate_hz, whose,
                cap.burst);
  return buf;
}

}  // namespace

// Everything the status thread owns; built and destroyed on that thread.
struct StatusServer::Loop {
  explicit Loop(StatusServer& s)
      : server(s),
        params(s.params_),
        handler(s.backend_),
        policy(s.group_, ::geteuid()),
        snapshots_total(s.params_.snapshots_total, Clock::now()) {}

  StatusServer& server;
  const StatusServerParams& params;
  RequestHandler handler;
  MotionPolicy policy;
  TokenBucket snapshots_total;
  std::list<ClientConnection> clients;  // stable addresses; pollfds[2 + i] is the i-th
  std::vector<pollfd> pollfds;
  std::array<char, kReadChunkBytes> chunk{};

  void count(std::atomic<std::uint64_t>& counter) { counter.fetch_add(1, std::memory_order_relaxed); }

  void build_pollfds() {
    pollfds.clear();
    pollfds.push_back({server.wake_fd_, POLLIN, 0});
    pollfds.push_back({server.socket_.fd(), POLLIN, 0});
    for (const ClientConnection& c : clients) pollfds.push_back({c.fd(), c.poll_events(), 0});
  }

  // 0 while a client has requests waiting for its next turn; else until the first idle deadline.
  int poll_timeout_ms(Clock::time_point now) const {
    if (clients.empty()) return -1;
    const auto timeout = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(params.idle_timeout_s));
    Clock::time_point first = Clock::time_point::max();
    for (const ClientConnection& c : clients) {
      if (c.has_request()) return 0;
      first = std::min(first, c.last_progress() + timeout);
    }
    if (first <= now) return 0;
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(first - now).count() + 1;
    return static_cast<int>(std::min<long long>(ms, std::numeric_limits<int>::max()));
  }

  void accept_all(Clock::time_point now) {
    while (true) {
      const int fd = ::accept4(server.socket_.fd(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;  // EAGAIN, or a connection that vanished: nothing to do either way
      if (clients.size() >= params.max_clients) {
        count(server.counters_.refused_full);
        send_now(fd, reply_line(error_reply("too many clients (" + std::to_string(params.max_clients) +
                                            " connected); try again later")));
        ::close(fd);
        continue;
      }
      const std::optional<PeerCredentials> peer = peer_credentials(fd);
      clients.emplace_back(fd, params.max_request_bytes, peer && policy.allows(*peer),
                           TokenBucket(params.snapshots_per_client, now), now);
      count(server.counters_.accepted);
    }
  }

  std::size_t total_unsent() const {
    std::size_t total = 0;
    for (const ClientConnection& c : clients) total += c.unsent_bytes();
    return total;
  }

  ClientConnection* biggest_consumer() {
    ClientConnection* biggest = nullptr;
    for (ClientConnection& c : clients)
      if (c.unsent_bytes() > 0 && (biggest == nullptr || c.unsent_bytes() > biggest->unsent_bytes())) biggest = &c;
    return biggest;
  }

  // Drops the clients with the most unread replies until `bytes` more fit under the global cap.
  // With nothing waiting anywhere, one reply alone always goes out.
  void make_room(ClientConnection& for_client, std::size_t bytes) {
    while (total_unsent() + bytes > params.max_total_output_bytes) {
      ClientConnection* biggest = biggest_consumer();
      if (biggest == nullptr) return;
      biggest->drop();
      count(server.counters_.dropped_output_cap);
      if (biggest == &for_client) return;
    }
  }

  void queue_reply(ClientConnection& c, const nlohmann::json& reply, Clock::time_point now) {
    count(server.counters_.requests);
    if (c.dropped()) return;
    if (c.unsent_bytes() > params.max_output_bytes) {
      c.drop();
      count(server.counters_.dropped_slow);
      return;
    }
    const std::string line = reply_line(reply);
    make_room(c, line.size());
    c.send(line, now);  // nothing when make_room dropped c
  }

  // Rate caps, checked before the PNG is drawn: the client's own, then everyone's.
  std::optional<std::string> admit_snapshot(ClientConnection& c, Clock::time_point now) {
    std::optional<std::string> refused;
    if (!c.snapshots().ready(now)) refused = "snapshot rate limit: " + rate_text(c.snapshots().cap(), "per client");
    else if (!snapshots_total.ready(now))
      refused = "snapshot rate limit: " + rate_text(snapshots_total.cap(), "for all clients together");
    if (refused) {
      count(server.counters_.snapshots_refused);
      return refused;
    }
    c.snapshots().take();
    snapshots_total.take();
    return std::nullopt;
  }

  void answer(ClientConnection& c, const ReadLine& line, Clock::time_point now) {
    if (line.too_long) {
      queue_reply(c, RequestHandler::too_long_reply(params.max_request_bytes), now);
      return;
    }
    RequestContext context{c.motion_allowed(), line.carried_out, [&] { return admit_snapshot(c, now); }};
    queue_reply(c, handler.handle(line.text, context), now);
  }

  // An operator's stop goes ahead of all other work of this wake-up (snapshots to render, other
  // clients' turns, its own client's earlier requests): the robot is told at once, and the stop
  // is answered in its place in the order (a stop carried out twice is still one stop).
  void stop_first() {
    for (ClientConnection& c : clients) {
      if (!c.motion_allowed()) continue;
      for (ReadLine& line : c.waiting()) {
        if (line.carried_out || !is_stop_request(line)) continue;
        try {
          line.carried_out = server.backend_.stop().ok;
        } catch (...) {  // its turn in the order tries again and reports the error
        }
      }
    }
  }

  // This client's turn: at most max_requests_per_wake of its waiting requests.
  void answer_some(ClientConnection& c, Clock::time_point now) {
    for (std::size_t n = 0; n < params.max_requests_per_wake && c.has_request() && !c.dropped(); ++n)
      answer(c, c.next_request(), now);
  }

  void transfer(ClientConnection& c, short revents, Clock::time_point now) {
    if (revents & POLLOUT) c.flush(now);
    if (revents & (POLLIN | POLLHUP | POLLERR)) c.read_once(chunk, now);
    if ((revents & POLLERR) && !(revents & POLLIN)) c.drop();
    // Both directions closed: nothing more can be sent, and POLLHUP would wake poll forever.
    if ((revents & POLLHUP) && c.input_closed()) c.drop();
  }

  void close_idle(Clock::time_point now) {
    const auto timeout = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(params.idle_timeout_s));
    for (ClientConnection& c : clients) {
      if (c.finished() || c.has_request() || now - c.last_progress() < timeout) continue;
      if (c.unsent_bytes() == 0)
        send_now(c.fd(), reply_line(error_reply("closing: idle for " + std::to_string(std::lround(params.idle_timeout_s)) +
                                                " s (no request, no reply read)")));
      c.drop();
      count(server.counters_.closed_idle);
    }
  }

  void reap() { clients.remove_if([](const ClientConnection& c) { return c.finished(); }); }

  // Returns false when stop() asked the thread to end.
  bool wake_once() {
    build_pollfds();
    const int rc = ::poll(pollfds.data(), pollfds.size(), poll_timeout_ms(Clock::now()));
    if (rc < 0) return errno == EINTR;
    if (pollfds[0].revents != 0) return false;
    const Clock::time_point now = Clock::now();
    std::size_t i = 2;
    for (ClientConnection& c : clients)
      if (pollfds[i++].revents != 0) transfer(c, pollfds[i - 1].revents, now);
    stop_first();
    for (ClientConnection& c : clients) answer_some(c, now);
    if (pollfds[1].revents & POLLIN) accept_all(now);
    close_idle(now);
    reap();
    return true;
  }
};

StatusServer::StatusServer(StatusServerParams params, StatusBackend& backend)
    : params_(validated(params)),
      backend_(backend),
      group_(resolve_group(params_)),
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
  const auto get = [](const std::atomic<std::uint64_t>& a) { return a.load(std::memory_order_relaxed); };
  StatusServerCounters c;
  c.accepted = get(counters_.accepted);
  c.refused_full = get(counters_.refused_full);
  c.dropped_slow = get(counters_.dropped_slow);
  c.requests = get(counters_.requests);
  c.closed_idle = get(counters_.closed_idle);
  c.dropped_output_cap = get(counters_.dropped_output_cap);
  c.snapshots_refused = get(counters_.snapshots_refused);
  return c;
}

}  // namespace cmn::status
