#pragma once
// Every twist a mock base was sent, with its stamp, in a ring preallocated at construction:
// recording never allocates; when the ring is full the oldest record is overwritten and counted.
//
// Threads: rt_record from one thread (the control thread); total() and overwritten() from any
// thread; records() and clear() only while nothing records (after the control thread stopped,
// or on the recording thread itself).

#include <atomic>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "hal/types.hpp"

namespace cmn::hal::mock {

struct TwistRecord {
  TimeNs stamp_ns = 0;
  Twist twist;
  friend bool operator==(const TwistRecord&, const TwistRecord&) = default;
};

class TwistRecorder {
 public:
  explicit TwistRecorder(std::size_t capacity) : ring_(capacity) {
    if (capacity == 0) throw std::invalid_argument("TwistRecorder: capacity must be > 0");
  }

  void rt_record(TimeNs stamp_ns, const Twist& t) noexcept {
    const std::uint64_t n = total_.load(std::memory_order_relaxed);
    ring_[n % ring_.size()] = {stamp_ns, t};
    if (n >= ring_.size()) overwritten_.fetch_add(1, std::memory_order_relaxed);
    total_.store(n + 1, std::memory_order_release);
  }

  // The kept records, oldest first (the last capacity() of them).
  std::vector<TwistRecord> records() const {
    const std::uint64_t n = total_.load(std::memory_order_acquire);
    const std::uint64_t kept = std::min<std::uint64_t>(n, ring_.size());
    std::vector<TwistRecord> out;
    out.reserve(kept);
    for (std::uint64_t i = n - kept; i < n; ++i) out.push_back(ring_[i % ring_.size()]);
    return out;
  }

  void clear() {
    total_.store(0, std::memory_order_release);
    overwritten_.store(0, std::memory_order_release);
  }

  std::uint64_t total() const noexcept { return total_.load(std::memory_order_acquire); }
  std::uint64_t overwritten() const noexcept {
    return overwritten_.load(std::memory_order_relaxed);
  }
  std::size_t capacity() const noexcept { return ring_.size(); }

 private:
  std::vector<TwistRecord> ring_;
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::uint64_t> overwritten_{0};
};

}  // namespace cmn::hal::mock
