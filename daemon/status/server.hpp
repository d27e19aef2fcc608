#pragma once
// The status server: a Unix stream socket served by one thread of its own (the "status" thread of
// docs/DESIGN.md §3), one JSON object per line each way (protocol: request_handler.hpp). poll()
// over non-blocking sockets serves many clients at once; no client can lock the others out:
//  - a request line is bounded (max_request_bytes; an overlong one is discarded with an error
//    reply and the connection stays usable);
//  - a connection that neither completes a request nor takes reply bytes for idle_timeout_s is
//    told so in one line and closed, so idle connections cannot hold every one of max_clients;
//  - each wake-up answers at most max_requests_per_wake requests of one client; the rest wait
//    for its next turn, after the other clients (and nothing more of it is read meanwhile);
//  - snapshots (rendering a PNG: the costly request) are capped per client and for all clients
//    together (token buckets); one past either cap gets an error reply "snapshot rate limit ...";
//  - replies wait in a per-client buffer; a client that keeps sending requests while more than
//    max_output_bytes of earlier replies are still unread is dropped (one large reply, such as a
//    snapshot, is always accepted), and when the replies waiting for all clients together would
//    pass max_total_output_bytes, the client with the most unread bytes is dropped (counted);
//  - past max_clients, a new connection gets one error line and is closed.
// Motion commands are allowed per connection from the peer's credentials (peer_credentials.hpp).
//
// Lifecycle: construct (opens the socket, throws StatusSocketError), start() (spawns the thread),
// stop() or destruction (wakes poll through an eventfd, joins, closes every client and the socket).
// The constructor, start() and stop() are called from one owning thread, never from the status
// thread; counters() from any thread.

#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "daemon/status/backend.hpp"
#include "daemon/status/listen_socket.hpp"
#include "daemon/status/token_bucket.hpp"

namespace cmn::status {

struct StatusServerParams {
  ListenParams listen;  // its group is ignored: the socket's group is `group` below
  // Name of the group whose members may send motion commands; the socket file is chown'ed to it
  // when bound here. Empty: only root and the daemon's own user may ("owner-only"). A group this
  // machine does not have (a developer's checkout: the package creates "cmn") means owner-only
  // too, with one warning through on_warning that says what to do.
  std::string group;
  std::size_t max_clients = 32;
  std::size_t max_request_bytes = 64 * 1024;
  std::size_t max_output_bytes = 16u << 20;        // unread replies of one client
  std::size_t max_total_output_bytes = 32u << 20;  // of all clients together
  double idle_timeout_s = 30.0;                    // > 0
  std::size_t max_requests_per_wake = 8;           // >= 1
  RateCap snapshots_per_client{2.0, 4.0};
  RateCap snapshots_total{8.0, 8.0};
  // Start-up warnings, one line each, from the constructor's thread. Empty: "cmnd: warning: ..."
  // on stderr.
  std::function<void(const std::string&)> on_warning;
};

struct StatusServerCounters {
  std::uint64_t accepted = 0;            // connections served
  std::uint64_t refused_full = 0;        // connections refused at max_clients
  std::uint64_t dropped_slow = 0;        // clients dropped for not reading their replies
  std::uint64_t requests = 0;            // lines answered (including error replies)
  std::uint64_t closed_idle = 0;         // connections closed by the idle timeout
  std::uint64_t dropped_output_cap = 0;  // clients dropped at max_total_output_bytes
  std::uint64_t snapshots_refused = 0;   // snapshot requests past a rate cap
};

class StatusServer {
 public:
  // Throws StatusSocketError for a socket that cannot be opened, std::invalid_argument for
  // params out of range.
  StatusServer(StatusServerParams params, StatusBackend& backend);
  ~StatusServer();
  StatusServer(const StatusServer&) = delete;
  StatusServer& operator=(const StatusServer&) = delete;

  // Starts the status thread, once per server. Throws std::logic_error when called again.
  void start();
  // Idempotent; returns once the thread has ended. Clients are disconnected.
  void stop();

  const std::filesystem::path& path() const;
  bool activated() const;  // the socket came from systemd
  StatusServerCounters counters() const;

 private:
  struct Loop;  // the status thread's state: clients, buffers, handler

  void run();

  StatusServerParams params_;
  StatusBackend& backend_;
  std::optional<gid_t> group_;  // resolved from params_.group before the socket is opened
  ListenSocket socket_;
  int wake_fd_ = -1;  // eventfd: stop() writes, the status thread polls
  bool started_ = false;
  std::thread thread_;

  // Written by the status thread, read by counters().
  struct AtomicCounters {
    std::atomic<std::uint64_t> accepted{0}, refused_full{0}, dropped_slow{0}, requests{0}, closed_idle{0},
        dropped_output_cap{0}, snapshots_refused{0};
  } counters_;
};

}  // namespace cmn::status
