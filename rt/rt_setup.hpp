#pragma once
// Real-time start-up: lock memory, prefault the stack, and give each thread its row of the thread
// table (rt/thread_table.hpp): scheduling policy and priority, CPU affinity, name.
//
// Never fails hard (DESIGN §3: a developer's laptop, CI and the simulator have no RT privileges):
// every step that is refused goes into RtReport::missing with the reason and what would grant it,
// and the daemon logs report.summary() once. Nothing here throws for a refused privilege (only
// std::bad_alloc, from building the messages).
//
// Threads: setup_process() on the main thread at start-up, before any other thread exists (so
// MCL_FUTURE covers their stacks). apply_thread_spec() on the thread being configured, as the
// first thing it does, before it enters its loop: it acts on the calling thread and allocates, so
// it is never called from inside a loop. Neither is for the cyclic path.
//
// Note: with mlockall(MCL_FUTURE) each new thread's whole stack (8 MiB by default) is locked and
// populated when the thread starts, which is why thread stacks should be sized deliberately.

#include <cstddef>
#include <string>
#include <vector>

#include "rt/thread_table.hpp"

namespace cmn::rt {

struct RtReport {
  std::vector<std::string> granted;  // e.g. "SCHED_FIFO 80 for cmn-control"
  std::vector<std::string> missing;  // e.g. "SCHED_FIFO 80 for cmn-control: Operation not
                                     //       permitted (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 80;
                                     //       RLIMIT_RTPRIO is 0)"

  bool all_granted() const { return missing.empty(); }
  void merge(const RtReport& other);
  // One line for the log: what was granted and what was not.
  std::string summary() const;
};

// The system calls behind the set-up, a seam so tests can refuse or record them. Each acts on the
// calling thread or process and returns 0 or an errno value. Cold path: virtual is fine.
class RtSystem {
 public:
  virtual ~RtSystem() = default;
  virtual int lock_all_memory() = 0;                        // mlockall(MCL_CURRENT | MCL_FUTURE)
  virtual int set_scheduler(int policy, int priority) = 0;  // pthread_setschedparam(self, ...)
  virtual int set_affinity(int cpu) = 0;                    // pthread_setaffinity_np(self, {cpu})
  virtual int set_name(const char* name) = 0;               // pthread_setname_np(self, name)
  virtual long rtprio_limit() = 0;              // RLIMIT_RTPRIO soft limit, -1 = unlimited
  virtual long long memlock_limit_bytes() = 0;  // RLIMIT_MEMLOCK soft limit, -1 = unlimited
};

// The real calls. Stateless; any thread.
class LinuxRtSystem final : public RtSystem {
 public:
  int lock_all_memory() override;
  int set_scheduler(int policy, int priority) override;
  int set_affinity(int cpu) override;
  int set_name(const char* name) override;
  long rtprio_limit() override;
  long long memlock_limit_bytes() override;
};

struct ProcessRtOptions {
  bool lock_memory = true;
  std::size_t stack_prefault_kib = 256;  // of the calling (main) thread's stack; 0 = none
};

// Main thread, at start-up.
RtReport setup_process(const ProcessRtOptions& options, RtSystem& system);

// The thread to configure, before its loop. stack_prefault_kib: how much of this thread's stack to
// touch now so the loop never page-faults on it (0 = none).
RtReport apply_thread_spec(const ThreadSpec& spec, RtSystem& system,
                           std::size_t stack_prefault_kib = 64);

// Calling thread: touches up to `kib` KiB of stack below the caller's frame so those pages are
// resident (and, after mlockall, locked). Stops short of the end of the stack, keeping a margin
// for the caller; returns the KiB actually touched.
std::size_t prefault_stack(std::size_t kib);

}  // namespace cmn::rt
