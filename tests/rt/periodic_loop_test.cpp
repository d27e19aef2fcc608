#include "rt/periodic_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <memory>
#include <thread>
#include <vector>

// The allocation counter of tests/support/counting_new.hpp, which replaces operator new for the
// whole cmn_tests binary; it may be included in only one translation unit (it is, in
// tests/estimators/discrete_bayes_filter_test.cpp), so this file declares the counter it defines.
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn::rt {
namespace {

constexpr TimeNs kPeriod = 10'000'000;  // 100 Hz
constexpr TimeNs kStart = 123'456;

struct Tick {
  std::uint64_t index;
  TimeNs deadline_ns;
  TimeNs wake_ns;
};

// Runs `n` ticks, the body working for work_ns(i) on tick i; returns what each tick saw.
template <class WorkFn>
std::vector<Tick> run_ticks(PeriodicLoop<ManualClock>& loop, ManualClock& clock, int n,
                            WorkFn work_ns) {
  std::vector<Tick> ticks;
  for (int i = 0; i < n; ++i) {
    loop.rt_step([&](auto& tick) {
      ticks.push_back({tick.index(), tick.deadline_ns(), tick.wake_ns()});
      clock.advance_ns(work_ns(i));
    });
  }
  return ticks;
}

TEST(RtPeriodicLoop, DeadlinesSitOnAnAbsoluteGridWhateverTheBodyTakes) {
  ManualClock clock(kStart);
  PeriodicLoop loop(clock, kPeriod);
  loop.rt_start();
  // Bodies of uneven length below one period: a relative sleep would drift by their sum.
  const auto ticks =
      run_ticks(loop, clock, 1000, [](int i) { return TimeNs{1'000'000 + (i % 7) * 1'234'567}; });
  for (std::size_t k = 0; k < ticks.size(); ++k) {
    ASSERT_EQ(ticks[k].index, k);
    ASSERT_EQ(ticks[k].deadline_ns, kStart + static_cast<TimeNs>(k + 1) * kPeriod) << k;
    ASSERT_EQ(ticks[k].wake_ns, ticks[k].deadline_ns);
  }
  const LoopStats& s = loop.rt_stats();
  EXPECT_EQ(s.iterations, 1000u);
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_EQ(s.skipped_periods, 0u);
  EXPECT_EQ(s.period_ns, kPeriod);
  EXPECT_EQ(s.wake_latency.count(), 1000u);
  EXPECT_EQ(s.wake_latency_max_ns(), 0);
  EXPECT_EQ(s.max_tick_ns, 1'000'000 + 6 * 1'234'567);
}

TEST(RtPeriodicLoop, LateWakeupOfThreeAndAHalfPeriodsSkipsThreeAndStaysOnTheGrid) {
  ManualClock clock(kStart);
  PeriodicLoop loop(clock, kPeriod);
  loop.rt_start();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(clock.script_wakeup_latency_ns(0));
  ASSERT_TRUE(clock.script_wakeup_latency_ns(kPeriod * 7 / 2));  // the 5th wake-up
  const auto ticks = run_ticks(loop, clock, 8, [](int) { return TimeNs{100'000}; });

  EXPECT_EQ(ticks[4].deadline_ns, kStart + 5 * kPeriod);
  EXPECT_EQ(ticks[4].wake_ns, kStart + 5 * kPeriod + kPeriod * 7 / 2);
  // Deadlines 6, 7 and 8 passed during the stall: skipped, not run back to back.
  EXPECT_EQ(ticks[5].deadline_ns, kStart + 9 * kPeriod);
  EXPECT_EQ(ticks[5].wake_ns, ticks[5].deadline_ns);
  EXPECT_EQ(ticks[7].deadline_ns, kStart + 11 * kPeriod);

  const LoopStats& s = loop.rt_stats();
  EXPECT_EQ(s.iterations, 8u);
  EXPECT_EQ(s.overruns, 1u);
  EXPECT_EQ(s.skipped_periods, 3u);
  EXPECT_EQ(s.wake_latency_max_ns(), kPeriod * 7 / 2);
  EXPECT_EQ(s.wake_latency_p50_ns(), 1'000);  // on time: the upper edge of the bin below 1 us
  EXPECT_EQ(loop.next_deadline_ns(), kStart + 12 * kPeriod);
}

TEST(RtPeriodicLoop, LongBodyIsAnOverrunAndTheMissedPeriodsAreSkipped) {
  ManualClock clock(0);
  PeriodicLoop loop(clock, kPeriod);
  loop.rt_start();
  // Tick 1 works 2.2 periods: it ends after deadlines 3 and 4, so the next tick is deadline 5.
  const auto ticks =
      run_ticks(loop, clock, 4, [](int i) { return i == 1 ? kPeriod * 22 / 10 : TimeNs{0}; });
  EXPECT_EQ(ticks[1].deadline_ns, 2 * kPeriod);
  EXPECT_EQ(ticks[2].deadline_ns, 5 * kPeriod);
  EXPECT_EQ(ticks[3].deadline_ns, 6 * kPeriod);
  EXPECT_EQ(loop.rt_stats().overruns, 1u);
  EXPECT_EQ(loop.rt_stats().skipped_periods, 2u);
}

TEST(RtPeriodicLoop, EndingExactlyOnTheNextDeadlineIsOnTime) {
  ManualClock clock(0);
  PeriodicLoop loop(clock, kPeriod);
  loop.rt_start();
  const auto on_time = run_ticks(loop, clock, 3, [](int) { return kPeriod; });
  EXPECT_EQ(on_time[1].deadline_ns, 2 * kPeriod);
  EXPECT_EQ(on_time[2].deadline_ns, 3 * kPeriod);
  EXPECT_EQ(loop.rt_stats().overruns, 0u);
  // One nanosecond more is an overrun of one period.
  const auto late = run_ticks(loop, clock, 2, [](int) { return kPeriod + 1; });
  EXPECT_EQ(late[0].deadline_ns, 4 * kPeriod);
  EXPECT_EQ(late[1].deadline_ns, 6 * kPeriod);
  EXPECT_EQ(loop.rt_stats().overruns, 2u);  // both late ticks
  EXPECT_EQ(loop.rt_stats().skipped_periods, 2u);
}

TEST(RtPeriodicLoop, RecordsEachReportedPhase) {
  ManualClock clock(0);
  PeriodicLoop loop(clock, kPeriod);
  auto body = [&](TimeNs compute_ns) {
    return [&clock, compute_ns](auto& tick) {
      clock.advance_ns(1'000'000);
      tick.rt_end_phase(LoopPhase::kRead);
      clock.advance_ns(compute_ns);
      tick.rt_end_phase(LoopPhase::kCompute);
      clock.advance_ns(500'000);
      tick.rt_end_phase(LoopPhase::kWrite);
      // kPublish not reported this tick
    };
  };
  loop.rt_step(body(5'000'000));
  loop.rt_step(body(3'000'000));
  const LoopStats& s = loop.rt_stats();
  const auto idx = [](LoopPhase p) { return static_cast<std::size_t>(p); };
  EXPECT_EQ(s.last_phase_ns[idx(LoopPhase::kRead)], 1'000'000);
  EXPECT_EQ(s.last_phase_ns[idx(LoopPhase::kCompute)], 3'000'000);
  EXPECT_EQ(s.max_phase_ns[idx(LoopPhase::kCompute)], 5'000'000);
  EXPECT_EQ(s.last_phase_ns[idx(LoopPhase::kWrite)], 500'000);
  EXPECT_EQ(s.last_phase_ns[idx(LoopPhase::kPublish)], 0);
  EXPECT_EQ(s.max_tick_ns, 6'500'000);
  EXPECT_EQ(loop_phase_name(LoopPhase::kCompute), "compute");
}

TEST(RtPeriodicLoop, RunStopsWhenTheFlagIsSetAndTheHeartbeatCountsTicks) {
  ManualClock clock(0);
  PeriodicLoop loop(clock, kPeriod);
  std::atomic<bool> stop{false};
  loop.rt_run(
      [&](auto& tick) {
        if (tick.index() == 41) stop.store(true);
      },
      stop);
  EXPECT_EQ(loop.heartbeat(), 42u);
  EXPECT_EQ(loop.rt_stats().iterations, 42u);
  EXPECT_EQ(clock.now_ns(), 42 * kPeriod);
}

TEST(RtPeriodicLoop, RejectsANonPositivePeriod) {
  ManualClock clock(0);
  EXPECT_THROW(PeriodicLoop(clock, 0), std::invalid_argument);
  EXPECT_THROW(PeriodicLoop(clock, -5), std::invalid_argument);
}

TEST(RtPeriodicLoop, TenThousandTicksAllocateNothing) {
  ManualClock clock(0);
  auto loop = std::make_unique<PeriodicLoop<ManualClock>>(clock, kPeriod);
  // The counter works: an allocation here is seen.
  const std::size_t before_probe = cmn::testing::g_allocations_on_this_thread;
  auto probe = std::make_unique<int>(1);
  ASSERT_EQ(cmn::testing::g_allocations_on_this_thread, before_probe + 1);

  const std::size_t before = cmn::testing::g_allocations_on_this_thread;
  for (int i = 0; i < 10'000; ++i) {
    if (i % 97 == 0) (void)clock.script_wakeup_latency_ns(kPeriod * 3 / 2);  // some overruns
    loop->rt_step([&](auto& tick) {
      clock.advance_ns(200'000);
      tick.rt_end_phase(LoopPhase::kRead);
      clock.advance_ns(1'000'000 + (i % 13) * 10'000);
      tick.rt_end_phase(LoopPhase::kCompute);
      tick.rt_end_phase(LoopPhase::kWrite);
      tick.rt_end_phase(LoopPhase::kPublish);
    });
  }
  EXPECT_EQ(cmn::testing::g_allocations_on_this_thread, before);
  EXPECT_EQ(loop->rt_stats().iterations, 10'000u);
  EXPECT_GT(loop->rt_stats().overruns, 0u);
}

// A supervisor-like reader polls the heartbeat and the stats snapshot while the loop runs: every
// snapshot is internally consistent (never torn) and nothing goes backwards. Run under TSan too.
TEST(RtPeriodicLoop, StatsAndHeartbeatAreReadableFromAnotherThread) {
  ManualClock clock(0);
  auto loop = std::make_unique<PeriodicLoop<ManualClock>>(clock, kPeriod);
  std::atomic<bool> stop{false};
  constexpr std::uint64_t kTicksToSee = 20'000;

  // Asserts return from this lambda only; the thread then still sets `stop`, so a failure
  // cannot hang the loop.
  auto poll = [&] {
    LoopStats snapshot;
    std::uint64_t version = 0;
    std::uint64_t last_iterations = 0;
    std::uint64_t last_heartbeat = 0;
    while (last_iterations < kTicksToSee) {
      const std::uint64_t heartbeat = loop->heartbeat();
      ASSERT_GE(heartbeat, last_heartbeat);
      last_heartbeat = heartbeat;
      if (loop->read_stats(snapshot, version) != SlotRead::kNew) continue;
      ASSERT_EQ(snapshot.wake_latency.count(), snapshot.iterations);
      ASSERT_EQ(snapshot.period_ns, kPeriod);
      ASSERT_GE(snapshot.iterations, last_iterations);
      ASSERT_EQ(version, snapshot.iterations);  // one publication per tick
      last_iterations = snapshot.iterations;
    }
  };
  std::thread reader([&] {
    poll();
    stop.store(true);
  });
  loop->rt_run([&](auto&) { clock.advance_ns(1'000); }, stop);
  reader.join();
  EXPECT_GE(loop->heartbeat(), kTicksToSee);
}

}  // namespace
}  // namespace cmn::rt
