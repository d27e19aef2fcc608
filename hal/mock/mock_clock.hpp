#pragma once
// The clock the mock devices stamp and replay by. A test usually drives a ManualClock by hand so
// every replay and every recorded twist is deterministic; steady_clock_fn() is CLOCK_MONOTONIC.
//
// Threads: a ClockFn may be called from any thread (the mocks call it on the control thread:
// calling a std::function that holds one pointer neither allocates nor locks).

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>

#include "hal/types.hpp"

namespace cmn::hal::mock {

using ClockFn = std::function<TimeNs()>;

// A clock that moves only when told to. Any thread may read or move it.
class ManualClock {
 public:
  explicit ManualClock(TimeNs start_ns = 0) : now_ns_(start_ns) {}
  TimeNs now_ns() const noexcept { return now_ns_.load(std::memory_order_acquire); }
  void set_ns(TimeNs t) noexcept { now_ns_.store(t, std::memory_order_release); }
  void advance_ns(TimeNs dt) noexcept { now_ns_.fetch_add(dt, std::memory_order_acq_rel); }
  void advance_s(double dt_s) noexcept {
    advance_ns(static_cast<TimeNs>(std::llround(dt_s * 1e9)));
  }
  // A ClockFn reading this clock; the clock must outlive every device given it.
  ClockFn fn() const {
    return [this] { return now_ns(); };
  }

 private:
  std::atomic<TimeNs> now_ns_;
};

inline ClockFn steady_clock_fn() {
  return [] {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  };
}

}  // namespace cmn::hal::mock
