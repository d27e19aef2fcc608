#pragma once
// The fixed-rate loop the control thread runs: sleep to an absolute deadline, run the body, account
// for the time (DESIGN §3, STYLE "Real-time side").
//
//   MonotonicClock clock;
//   PeriodicLoop loop(clock, 10'000'000);             // 100 Hz
//   loop.rt_run([&](auto& tick) {
//     read_inputs();   tick.rt_end_phase(LoopPhase::kRead);
//     run_control();   tick.rt_end_phase(LoopPhase::kCompute);
//     send_twist();    tick.rt_end_phase(LoopPhase::kWrite);
//     push_events();   tick.rt_end_phase(LoopPhase::kPublish);
//   }, stop_flag);
//
// Timing policy:
// - Deadlines sit on a grid fixed at rt_start(): deadline k = start + k * period, computed by
//   multiplication, so no error accumulates (no drift).
// - Wake-up latency = when the clock returned from the sleep - the deadline; every tick records it
//   in a fixed-bin histogram.
// - Overrun: the tick (late wake-up included) ended after the next deadline. The deadlines it ran
//   past are SKIPPED, not run back to back to catch up (a burst of stale control ticks is worse
//   than a missing one; ros2_control's sleeping_policies do the same): the next deadline is the
//   first grid point after the end of the tick. E.g. a wake-up 3.5 periods late skips 3 periods
//   and the next tick is on the grid. `skipped_periods` counts them.
// - Phases: the body calls tick.rt_end_phase(p) when phase p is done; its duration is the time
//   since the previous phase ended (or the wake-up). The loop keeps the last and max of each.
//
// Threads: the constructor on any thread (before the loop runs); everything named rt_ on the
// control thread only, where nothing allocates, locks, logs or blocks except the deadline sleep.
// heartbeat() and read_stats() from any thread (the supervisor, the status server): the heartbeat
// is an atomic counter, the stats a LatestSlot snapshot published after every tick.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string_view>

#include "rt/clock.hpp"
#include "rt/latency_histogram.hpp"
#include "rt/latest_slot.hpp"

namespace cmn::rt {

enum class LoopPhase : std::uint8_t { kRead, kCompute, kWrite, kPublish };
inline constexpr std::size_t kLoopPhaseCount = 4;

constexpr std::string_view loop_phase_name(LoopPhase p) {
  constexpr std::array<std::string_view, kLoopPhaseCount> kNames = {"read", "compute", "write",
                                                                    "publish"};
  return kNames[static_cast<std::size_t>(p)];
}

// Trivially copyable, so it crosses threads through a LatestSlot.
struct LoopStats {
  TimeNs period_ns = 0;
  std::uint64_t iterations = 0;                         // ticks whose body ran
  std::uint64_t overruns = 0;                           // ticks that ended after the next deadline
  std::uint64_t skipped_periods = 0;                    // deadlines passed over because of overruns
  TimeNs max_tick_ns = 0;                               // wake-up to end of body, worst tick
  std::array<TimeNs, kLoopPhaseCount> last_phase_ns{};  // of the latest tick (0 = not reported)
  std::array<TimeNs, kLoopPhaseCount> max_phase_ns{};
  LatencyHistogram wake_latency;  // actual wake-up - deadline

  TimeNs wake_latency_p50_ns() const noexcept { return wake_latency.percentile_ns(0.50); }
  TimeNs wake_latency_p99_ns() const noexcept { return wake_latency.percentile_ns(0.99); }
  TimeNs wake_latency_p999_ns() const noexcept { return wake_latency.percentile_ns(0.999); }
  TimeNs wake_latency_max_ns() const noexcept { return wake_latency.max_ns(); }
};

template <LoopClock Clock>
class PeriodicLoop;

// What the body sees of its tick. Control thread only; valid during the body call.
template <LoopClock Clock>
class LoopTick {
 public:
  std::uint64_t index() const noexcept { return index_; }  // 0 for the first tick
  TimeNs deadline_ns() const noexcept { return deadline_ns_; }
  TimeNs wake_ns() const noexcept { return wake_ns_; }
  TimeNs period_ns() const noexcept { return period_ns_; }

  // Phase `phase` ended now. Reporting a phase twice in one tick adds the durations.
  void rt_end_phase(LoopPhase phase) noexcept {
    const TimeNs now = clock_.now_ns();
    phase_ns_[static_cast<std::size_t>(phase)] += now - last_mark_ns_;
    last_mark_ns_ = now;
  }

 private:
  friend class PeriodicLoop<Clock>;
  LoopTick(const Clock& clock, std::uint64_t index, TimeNs deadline_ns, TimeNs wake_ns,
           TimeNs period_ns) noexcept
      : clock_(clock),
        index_(index),
        deadline_ns_(deadline_ns),
        wake_ns_(wake_ns),
        period_ns_(period_ns),
        last_mark_ns_(wake_ns) {}

  const Clock& clock_;
  std::uint64_t index_;
  TimeNs deadline_ns_;
  TimeNs wake_ns_;
  TimeNs period_ns_;
  TimeNs last_mark_ns_;
  std::array<TimeNs, kLoopPhaseCount> phase_ns_{};
};

template <LoopClock Clock>
class PeriodicLoop {
 public:
  // Configure time: throws std::invalid_argument unless period_ns > 0.
  PeriodicLoop(Clock& clock, TimeNs period_ns) : clock_(clock), period_ns_(period_ns) {
    if (period_ns <= 0) throw std::invalid_argument("PeriodicLoop: period_ns must be > 0");
    stats_.period_ns = period_ns;
  }
  PeriodicLoop(const PeriodicLoop&) = delete;
  PeriodicLoop& operator=(const PeriodicLoop&) = delete;

  // Control thread: fixes the deadline grid at now; the first tick's deadline is one period
  // later. rt_step calls it if nobody did.
  void rt_start() noexcept {
    start_ns_ = clock_.now_ns();
    grid_index_ = 1;
    started_ = true;
  }

  // Control thread: one tick. Sleeps to the next deadline, runs body(LoopTick<Clock>&), accounts
  // for the time, publishes the stats, advances the heartbeat.
  template <class Body>
  void rt_step(Body&& body) {
    if (!started_) rt_start();
    const TimeNs deadline_ns = next_deadline_ns();
    clock_.sleep_until_ns(deadline_ns);
    LoopTick<Clock> tick(clock_, stats_.iterations, deadline_ns, clock_.now_ns(), period_ns_);
    body(tick);
    const TimeNs end_ns = clock_.now_ns();
    account(tick, end_ns);
    stats_slot_.write(stats_);
    heartbeat_.fetch_add(1, std::memory_order_release);
  }

  // Control thread: rt_start(), then ticks until `stop` is set (checked after each tick, so a
  // stop takes effect within one period plus the body).
  template <class Body>
  void rt_run(Body&& body, const std::atomic<bool>& stop) {
    rt_start();
    while (!stop.load(std::memory_order_acquire)) rt_step(body);
  }

  // Control thread: the deadline the next rt_step sleeps to.
  TimeNs next_deadline_ns() const noexcept { return start_ns_ + grid_index_ * period_ns_; }
  // Control thread: the live stats (other threads use read_stats).
  const LoopStats& rt_stats() const noexcept { return stats_; }
  TimeNs period_ns() const noexcept { return period_ns_; }

  // Any thread: ticks completed. A supervisor that sees it stop advancing knows the loop hangs.
  std::uint64_t heartbeat() const noexcept { return heartbeat_.load(std::memory_order_acquire); }
  // Any thread: the stats as of the latest completed tick (LatestSlot semantics).
  SlotRead read_stats(LoopStats& out, std::uint64_t& last_seen_version) const noexcept {
    return stats_slot_.read(out, last_seen_version);
  }

 private:
  void account(const LoopTick<Clock>& tick, TimeNs end_ns) noexcept {
    ++stats_.iterations;
    stats_.wake_latency.record(tick.wake_ns() - tick.deadline_ns());
    const TimeNs tick_ns = end_ns - tick.wake_ns();
    if (tick_ns > stats_.max_tick_ns) stats_.max_tick_ns = tick_ns;
    for (std::size_t p = 0; p < kLoopPhaseCount; ++p) {
      stats_.last_phase_ns[p] = tick.phase_ns_[p];
      if (tick.phase_ns_[p] > stats_.max_phase_ns[p]) stats_.max_phase_ns[p] = tick.phase_ns_[p];
    }
    const std::int64_t missed = missed_deadlines(tick.deadline_ns(), end_ns);
    if (missed > 0) {
      ++stats_.overruns;
      stats_.skipped_periods += static_cast<std::uint64_t>(missed);
    }
    grid_index_ += 1 + missed;
  }

  // Grid deadlines after `deadline_ns` that had already passed when the tick ended at `end_ns`.
  // Ending exactly on the next deadline is on time: that tick then starts without sleeping.
  std::int64_t missed_deadlines(TimeNs deadline_ns, TimeNs end_ns) const noexcept {
    const TimeNs late_ns = end_ns - deadline_ns;
    return late_ns > period_ns_ ? (late_ns - 1) / period_ns_ : 0;
  }

  Clock& clock_;
  const TimeNs period_ns_;
  // Control thread only.
  TimeNs start_ns_ = 0;
  std::int64_t grid_index_ = 1;
  bool started_ = false;
  LoopStats stats_;
  // Written by the control thread, read by any.
  LatestSlot<LoopStats> stats_slot_;
  std::atomic<std::uint64_t> heartbeat_{0};
};

}  // namespace cmn::rt
