#pragma once
// The clocks a PeriodicLoop runs on (rt/periodic_loop.hpp takes the clock as a template
// parameter, so a tick costs no virtual call). Time is cmn::hal::TimeNs: int64 nanoseconds on
// CLOCK_MONOTONIC, the same stamp every HAL sample carries.
//
//   MonotonicClock  the real one: clock_gettime / clock_nanosleep(TIMER_ABSTIME).
//   ManualClock     tests and cmn-sim: time moves only when told, so loop timing is exact and
//                   deterministic; a scripted latency per wake-up simulates late wake-ups.

#include <time.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <concepts>
#include <cstddef>

#include "hal/types.hpp"

namespace cmn::rt {

using hal::TimeNs;

// What PeriodicLoop needs of a clock. sleep_until_ns returns at or after the deadline (a real
// clock may return later: that lateness is the wake-up latency the loop measures).
template <class C>
concept LoopClock = requires(C& c, const C& cc, TimeNs t) {
  { cc.now_ns() } -> std::same_as<TimeNs>;
  { c.sleep_until_ns(t) } -> std::same_as<void>;
};

// Any thread may call either function; both are async-signal-safe system calls that never
// allocate. The object has no state.
class MonotonicClock {
 public:
  TimeNs now_ns() const noexcept {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<TimeNs>(ts.tv_sec) * kNsPerS + static_cast<TimeNs>(ts.tv_nsec);
  }

  // Absolute deadline, so time spent before the call does not shift the wake-up (no drift).
  // A signal interrupts clock_nanosleep with EINTR; it is retried with the same deadline.
  void sleep_until_ns(TimeNs deadline_ns) noexcept {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
    ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }

 private:
  static constexpr TimeNs kNsPerS = 1'000'000'000;
};

// A clock that moves only when told. One thread drives it (advance_ns, sleep_until_ns, the
// latency script); now_ns may be read from any thread, so a sim daemon's other threads can stamp
// with it. Never allocates.
class ManualClock {
 public:
  static constexpr std::size_t kMaxScriptedWakeups = 64;

  explicit ManualClock(TimeNs start_ns = 0) noexcept : now_ns_(start_ns) {}

  TimeNs now_ns() const noexcept { return now_ns_.load(std::memory_order_acquire); }

  // Driving thread: time passes (a loop body "working" for duration_ns). Negative is ignored:
  // monotonic time never goes back.
  void advance_ns(TimeNs duration_ns) noexcept {
    if (duration_ns > 0) now_ns_.store(now_ns() + duration_ns, std::memory_order_release);
  }

  // Driving thread: jumps to the deadline (or stays, if already past it), then adds the next
  // scripted latency, if any, as a late wake-up would.
  void sleep_until_ns(TimeNs deadline_ns) noexcept {
    TimeNs t = now_ns();
    if (deadline_ns > t) t = deadline_ns;
    now_ns_.store(t + next_scripted_latency_ns(), std::memory_order_release);
    ++sleeps_;
  }

  // Driving thread: the next wake-ups are late by these amounts, in order, one per
  // sleep_until_ns (then on time again). Returns false, scripting nothing more, when the script
  // would exceed kMaxScriptedWakeups pending entries.
  bool script_wakeup_latency_ns(TimeNs latency_ns) noexcept {
    if (script_size_ == kMaxScriptedWakeups) return false;
    script_[(script_head_ + script_size_) % kMaxScriptedWakeups] = latency_ns > 0 ? latency_ns : 0;
    ++script_size_;
    return true;
  }

  // How many times sleep_until_ns has been called (driving thread).
  std::size_t sleeps() const noexcept { return sleeps_; }

 private:
  TimeNs next_scripted_latency_ns() noexcept {
    if (script_size_ == 0) return 0;
    const TimeNs latency_ns = script_[script_head_];
    script_head_ = (script_head_ + 1) % kMaxScriptedWakeups;
    --script_size_;
    return latency_ns;
  }

  std::atomic<TimeNs> now_ns_;
  // Driving thread only.
  std::array<TimeNs, kMaxScriptedWakeups> script_{};
  std::size_t script_head_ = 0;
  std::size_t script_size_ = 0;
  std::size_t sleeps_ = 0;
};

static_assert(LoopClock<MonotonicClock>);
static_assert(LoopClock<ManualClock>);

}  // namespace cmn::rt
