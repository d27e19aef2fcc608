#pragma once
// Splits a byte stream into request lines, with a bound on the length of one line so that a
// client cannot make the server buffer without limit. A line longer than the bound is discarded up
// to its newline and reported once, so the connection stays usable for the next request.
//
// Owned by one client connection; used only on the status thread.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace cmn::status {

struct ReadLine {
  std::string text;       // without the newline (and without a trailing '\r')
  bool too_long = false;  // text is empty: the line exceeded the bound and was discarded
  bool carried_out = false;  // never set by the reader: the server ran it ahead of its turn (a stop)
};

class LineReader {
 public:
  explicit LineReader(std::size_t max_line_bytes) : max_line_bytes_(max_line_bytes) {}

  // Appends `bytes` and moves every complete line into `out`, in order. An overlong line is
  // reported as soon as it crosses the bound (its remaining bytes are dropped as they come).
  void feed(std::string_view bytes, std::vector<ReadLine>& out);

  // Bytes of the unfinished line held now (never more than max_line_bytes).
  std::size_t pending_bytes() const { return partial_.size(); }

 private:
  void append_partial(std::string_view piece, std::vector<ReadLine>& out);

  std::size_t max_line_bytes_;
  std::string partial_;
  bool discarding_ = false;  // inside an overlong line, until its newline
};

}  // namespace cmn::status
