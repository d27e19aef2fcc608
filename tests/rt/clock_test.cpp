#include "rt/clock.hpp"

#include <gtest/gtest.h>

namespace cmn::rt {
namespace {

TEST(RtManualClock, MovesOnlyWhenTold) {
  ManualClock clock(1'000);
  EXPECT_EQ(clock.now_ns(), 1'000);
  EXPECT_EQ(clock.now_ns(), 1'000);
  clock.advance_ns(250);
  EXPECT_EQ(clock.now_ns(), 1'250);
  clock.advance_ns(-100);  // never backwards
  EXPECT_EQ(clock.now_ns(), 1'250);
}

TEST(RtManualClock, SleepJumpsToTheDeadlineOrStaysIfPast) {
  ManualClock clock(0);
  clock.sleep_until_ns(5'000);
  EXPECT_EQ(clock.now_ns(), 5'000);
  clock.sleep_until_ns(4'000);  // already past: returns at once
  EXPECT_EQ(clock.now_ns(), 5'000);
  EXPECT_EQ(clock.sleeps(), 2u);
}

TEST(RtManualClock, ScriptedLatencyDelaysTheNextWakeupsInOrder) {
  ManualClock clock(0);
  ASSERT_TRUE(clock.script_wakeup_latency_ns(300));
  ASSERT_TRUE(clock.script_wakeup_latency_ns(70));
  clock.sleep_until_ns(1'000);
  EXPECT_EQ(clock.now_ns(), 1'300);
  clock.sleep_until_ns(2'000);
  EXPECT_EQ(clock.now_ns(), 2'070);
  clock.sleep_until_ns(3'000);  // script used up: on time again
  EXPECT_EQ(clock.now_ns(), 3'000);
}

TEST(RtManualClock, ScriptIsBoundedAndReportsWhenFull) {
  ManualClock clock(0);
  for (std::size_t i = 0; i < ManualClock::kMaxScriptedWakeups; ++i) {
    ASSERT_TRUE(clock.script_wakeup_latency_ns(1));
  }
  EXPECT_FALSE(clock.script_wakeup_latency_ns(1));
  clock.sleep_until_ns(10);  // frees one entry
  EXPECT_TRUE(clock.script_wakeup_latency_ns(1));
}

TEST(RtMonotonicClock, SleepsToAnAbsoluteDeadlineAndNeverReturnsEarly) {
  MonotonicClock clock;
  const TimeNs start = clock.now_ns();
  EXPECT_GT(start, 0);
  const TimeNs deadline = start + 2'000'000;  // 2 ms
  clock.sleep_until_ns(deadline);
  EXPECT_GE(clock.now_ns(), deadline);  // a lower bound only: how late it woke is not asserted
  const TimeNs past = clock.now_ns() - 1'000'000;
  clock.sleep_until_ns(past);  // a deadline in the past returns at once (not asserted how fast)
  EXPECT_GE(clock.now_ns(), deadline);
}

}  // namespace
}  // namespace cmn::rt
