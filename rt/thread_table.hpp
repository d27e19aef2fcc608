#pragma once
// The one table of cmnd's threads (docs/DESIGN.md §3): name, scheduling policy, priority, CPU and
// period. Every thread the daemon starts takes its row from here and applies it with
// apply_thread_spec (rt/rt_setup.hpp), and the systemd unit's LimitRTPRIO must cover the highest
// SCHED_FIFO priority here (tests/rt/thread_table_test.cpp checks the unit file against it).
//
// constexpr data only: any thread may read it at any time.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hal/types.hpp"

namespace cmn::rt {

using hal::TimeNs;

enum class SchedPolicy : std::uint8_t {
  kFifo,   // SCHED_FIFO: runs until it blocks, preempts every kOther thread
  kOther,  // SCHED_OTHER: the normal time-shared policy (priority must be 0)
};

enum class ThreadRole : std::uint8_t {
  kControl,       // the fixed-rate control loop (rt/periodic_loop.hpp)
  kDeviceReader,  // one per serial / CAN device: parse bytes, publish the latest sample
  kWorker,        // measure -> localize -> plan -> next command
  kStatus,        // Unix-socket status server
  kSupervisor,    // watchdog: heartbeat advanced? devices alive? then WATCHDOG=1
  kFilterHelper,  // navigation.continuous.filter_threads - 1 of them: the worker's share of the
                  // particle filter's measurement (daemon/runtime/worker_pool.hpp)
};
inline constexpr std::size_t kThreadRoleCount = 6;

struct ThreadSpec {
  ThreadRole role;
  // The OS thread name (pthread_setname_np, visible in `top -H` and `ps -L`); Linux allows 15
  // characters. Device readers share one row; their name is the same for every device.
  std::string_view name;
  SchedPolicy policy;
  int priority;      // 1..99 for kFifo, 0 for kOther
  int cpu;           // the one CPU to pin to, or -1 for any CPU
  TimeNs period_ns;  // nominal period, 0 for event-driven threads
};

inline constexpr TimeNs kNsPerSecond = 1'000'000'000;
inline constexpr std::size_t kMaxThreadNameChars = 15;

// Control-loop rate: the default and the range the daemon's config accepts (DESIGN §3).
inline constexpr double kControlRateDefaultHz = 100.0;
inline constexpr double kControlRateMinHz = 50.0;
inline constexpr double kControlRateMaxHz = 1000.0;

// Ordered by ThreadRole so thread_spec() is an index.
inline constexpr std::array<ThreadSpec, kThreadRoleCount> kThreadTable{{
    {ThreadRole::kControl, "cmn-control", SchedPolicy::kFifo, 80, -1, kNsPerSecond / 100},
    {ThreadRole::kDeviceReader, "cmn-reader", SchedPolicy::kFifo, 70, -1, 0},
    {ThreadRole::kWorker, "cmn-worker", SchedPolicy::kOther, 0, -1, 0},
    {ThreadRole::kStatus, "cmn-status", SchedPolicy::kOther, 0, -1, 0},
    {ThreadRole::kSupervisor, "cmn-supervisor", SchedPolicy::kOther, 0, -1, kNsPerSecond / 5},
    {ThreadRole::kFilterHelper, "cmn-filter", SchedPolicy::kOther, 0, -1, 0},
}};

constexpr const ThreadSpec& thread_spec(ThreadRole role) {
  return kThreadTable[static_cast<std::size_t>(role)];
}

// The highest SCHED_FIFO priority in the table: what LimitRTPRIO must allow.
constexpr int max_fifo_priority() {
  int max_prio = 0;
  for (const ThreadSpec& s : kThreadTable) {
    if (s.policy == SchedPolicy::kFifo && s.priority > max_prio) max_prio = s.priority;
  }
  return max_prio;
}

// The checks a hand edit of the table must pass, at compile time.
constexpr bool thread_table_is_consistent() {
  for (std::size_t i = 0; i < kThreadTable.size(); ++i) {
    const ThreadSpec& s = kThreadTable[i];
    if (static_cast<std::size_t>(s.role) != i) return false;
    if (s.name.empty() || s.name.size() > kMaxThreadNameChars) return false;
    if (s.policy == SchedPolicy::kFifo && (s.priority < 1 || s.priority > 99)) return false;
    if (s.policy == SchedPolicy::kOther && s.priority != 0) return false;
    if (s.cpu < -1 || s.period_ns < 0) return false;
  }
  return true;
}
static_assert(thread_table_is_consistent());
static_assert(thread_spec(ThreadRole::kControl).priority >
                  thread_spec(ThreadRole::kDeviceReader).priority,
              "the control loop must preempt the device readers");

constexpr std::string_view sched_policy_name(SchedPolicy p) {
  return p == SchedPolicy::kFifo ? "SCHED_FIFO" : "SCHED_OTHER";
}

}  // namespace cmn::rt
