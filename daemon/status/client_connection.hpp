#pragma once
// One accepted connection of the status server: its socket, the request lines read but not yet
// answered, the reply bytes not yet sent, its snapshot allowance, and when it last made progress
// (for the idle timeout). Bounded by construction: it reads only while no request of it waits, one
// chunk at a time, so a client that pipelines is held back by its own socket buffer, not by the
// server's memory; a reply buffer that grew for one large reply is released once sent.
//
// Owned and used by the status thread only.

#include <chrono>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/status/line_reader.hpp"
#include "daemon/status/token_bucket.hpp"

namespace cmn::status {

class ClientConnection {
 public:
  using Clock = std::chrono::steady_clock;

  // Takes ownership of `fd` (non-blocking); closes it on destruction.
  ClientConnection(int fd, std::size_t max_line_bytes, bool motion_allowed, TokenBucket snapshots,
                   Clock::time_point now);
  ~ClientConnection();
  ClientConnection(const ClientConnection&) = delete;
  ClientConnection& operator=(const ClientConnection&) = delete;

  int fd() const { return fd_; }
  bool motion_allowed() const { return motion_allowed_; }
  TokenBucket& snapshots() { return snapshots_; }

  // The poll events to wait for: input while no request waits, output while replies wait.
  short poll_events() const;

  // Reads one chunk and splits it into requests (blank lines dropped); does nothing while a
  // request still waits. EOF and socket errors are remembered (finished()).
  void read_once(std::span<char> chunk, Clock::time_point now);
  bool has_request() const { return next_ < requests_.size(); }
  // The oldest waiting request. Precondition: has_request().
  ReadLine next_request();
  // Every request read and not yet answered, oldest first.
  std::span<ReadLine> waiting() { return std::span<ReadLine>(requests_).subspan(next_); }

  // Appends one reply line and sends what the socket takes now.
  void send(std::string_view line, Clock::time_point now);
  // Sends waiting reply bytes until the socket would block.
  void flush(Clock::time_point now);
  std::size_t unsent_bytes() const { return out_.size() - out_offset_; }

  // The peer sent EOF: nothing more will be read.
  void close_input() { input_closed_ = true; }
  bool input_closed() const { return input_closed_; }
  // Closes at the end of this wake-up: waiting requests are not carried out, unsent replies are
  // thrown away (their memory at once).
  void drop();
  bool dropped() const { return dropped_; }
  // Dropped, or the peer has said EOF and everything it asked has been answered and sent.
  bool finished() const { return dropped_ || (input_closed_ && !has_request() && unsent_bytes() == 0); }

  // The last complete request read or reply byte taken by the peer (or the accept).
  Clock::time_point last_progress() const { return last_progress_; }

 private:
  void release_output();

  int fd_;
  LineReader reader_;
  bool motion_allowed_;
  TokenBucket snapshots_;
  std::vector<ReadLine> requests_;  // from next_ on: read, not yet answered
  std::size_t next_ = 0;
  std::string out_;  // reply bytes; unsent from out_offset_ on
  std::size_t out_offset_ = 0;
  bool input_closed_ = false;
  bool dropped_ = false;
  Clock::time_point last_progress_;
};

}  // namespace cmn::status
