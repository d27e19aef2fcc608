#include "daemon/status/client_connection.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace cmn::status {

namespace {

// A reply buffer above this is given back once sent (the daemon's memory is locked).
constexpr std::size_t kKeepOutputCapacityBytes = 64 * 1024;
// Requests of one chunk: its vector is given back when it was this large.
constexpr std::size_t kKeepRequestCapacity = 256;

bool blank(const ReadLine& l) { return !l.too_long && l.text.find_first_not_of(" \t") == std::string::npos; }

}  // namespace

ClientConnection::ClientConnection(int fd, std::size_t max_line_bytes, bool motion_allowed, TokenBucket snapshots,
                                   Clock::time_point now)
    : fd_(fd), reader_(max_line_bytes), motion_allowed_(motion_allowed), snapshots_(snapshots), last_progress_(now) {}

ClientConnection::~ClientConnection() { ::close(fd_); }

short ClientConnection::poll_events() const {
  short events = 0;
  if (!dropped_ && !input_closed_ && !has_request()) events = POLLIN;
  if (unsent_bytes() > 0) events = static_cast<short>(events | POLLOUT);
  return events;
}

void ClientConnection::read_once(std::span<char> chunk, Clock::time_point now) {
  if (dropped_ || input_closed_ || has_request()) return;
  const ssize_t n = ::recv(fd_, chunk.data(), chunk.size(), MSG_DONTWAIT);
  if (n == 0) {
    input_closed_ = true;  // an unfinished last line is dropped with the connection
    return;
  }
  if (n < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) drop();
    return;
  }
  if (requests_.capacity() > kKeepRequestCapacity) std::vector<ReadLine>().swap(requests_);
  requests_.clear();
  next_ = 0;
  reader_.feed(std::string_view(chunk.data(), static_cast<std::size_t>(n)), requests_);
  if (!requests_.empty()) last_progress_ = now;  // a newline (or an overlong line) ends a request
  std::erase_if(requests_, blank);                // no request, no reply
}

ReadLine ClientConnection::next_request() {
  ReadLine line = std::move(requests_[next_++]);
  if (next_ == requests_.size()) requests_.clear(), next_ = 0;
  return line;
}

void ClientConnection::send(std::string_view line, Clock::time_point now) {
  if (dropped_) return;
  out_.append(line);
  flush(now);
}

void ClientConnection::flush(Clock::time_point now) {
  while (!dropped_ && unsent_bytes() > 0) {
    const ssize_t n = ::send(fd_, out_.data() + out_offset_, unsent_bytes(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (errno == EINTR) continue;
      drop();
      return;
    }
    out_offset_ += static_cast<std::size_t>(n);
    last_progress_ = now;
  }
  if (unsent_bytes() == 0) release_output();
  else if (out_offset_ > kKeepOutputCapacityBytes && out_offset_ > out_.size() / 2)
    out_.erase(0, out_offset_), out_offset_ = 0;  // what was sent goes, so the buffer holds only what waits
}

void ClientConnection::drop() {
  dropped_ = true;
  std::vector<ReadLine>().swap(requests_);
  next_ = 0;
  out_offset_ = out_.size();
  release_output();
}

void ClientConnection::release_output() {
  if (out_.capacity() > kKeepOutputCapacityBytes) std::string().swap(out_);
  else out_.clear();
  out_offset_ = 0;
}

}  // namespace cmn::status
