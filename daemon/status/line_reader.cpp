#include "daemon/status/line_reader.hpp"

namespace cmn::status {

void LineReader::append_partial(std::string_view piece, std::vector<ReadLine>& out) {
  if (discarding_) return;
  if (partial_.size() + piece.size() > max_line_bytes_) {
    partial_.clear();
    discarding_ = true;
    out.push_back({"", true});
    return;
  }
  partial_.append(piece);
}

void LineReader::feed(std::string_view bytes, std::vector<ReadLine>& out) {
  while (!bytes.empty()) {
    const std::size_t nl = bytes.find('\n');
    if (nl == std::string_view::npos) {
      append_partial(bytes, out);
      return;
    }
    append_partial(bytes.substr(0, nl), out);
    bytes.remove_prefix(nl + 1);
    if (discarding_) {
      discarding_ = false;
      continue;
    }
    if (!partial_.empty() && partial_.back() == '\r') partial_.pop_back();
    out.push_back({std::move(partial_), false});
    partial_.clear();
  }
}

}  // namespace cmn::status
