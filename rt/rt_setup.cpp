#include "rt/rt_setup.hpp"

#include <alloca.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <system_error>

namespace cmn::rt {

namespace {

constexpr std::size_t kKiB = 1024;
constexpr std::size_t kPageBytes = 4096;  // touching every 4 KiB hits every page on any size
// Stack left untouched below the prefault, for the frames the caller goes on to use.
constexpr std::size_t kStackMarginBytes = 64 * kKiB;

std::string error_text(int err) { return std::generic_category().message(err); }

std::string limit_text(long long value) {
  return value < 0 ? std::string("unlimited") : std::to_string(value);
}

std::string scheduler_label(const ThreadSpec& spec) {
  std::string label(sched_policy_name(spec.policy));
  if (spec.policy == SchedPolicy::kFifo) label += " " + std::to_string(spec.priority);
  return label + " for " + std::string(spec.name);
}

void apply_scheduler(const ThreadSpec& spec, RtSystem& system, RtReport& report) {
  const bool fifo = spec.policy == SchedPolicy::kFifo;
  // SCHED_OTHER is set explicitly too: a thread inherits its creator's policy, and a worker
  // started from the control thread must not run at FIFO 80.
  const int err = system.set_scheduler(fifo ? SCHED_FIFO : SCHED_OTHER, fifo ? spec.priority : 0);
  const std::string label = scheduler_label(spec);
  if (err == 0) {
    report.granted.push_back(label);
    return;
  }
  std::string why = label + ": " + error_text(err);
  if (fifo && err == EPERM) {
    why += " (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= " + std::to_string(spec.priority) +
           "; RLIMIT_RTPRIO is " + limit_text(system.rtprio_limit()) + ")";
  }
  report.missing.push_back(why);
}

void apply_affinity(const ThreadSpec& spec, RtSystem& system, RtReport& report) {
  if (spec.cpu < 0) return;  // any CPU: nothing to ask for
  const std::string label = "CPU " + std::to_string(spec.cpu) + " for " + std::string(spec.name);
  const int err = spec.cpu < CPU_SETSIZE ? system.set_affinity(spec.cpu) : EINVAL;
  if (err == 0) {
    report.granted.push_back(label);
  } else {
    report.missing.push_back(label + ": " + error_text(err) +
                             (err == EINVAL ? " (no such CPU online)" : ""));
  }
}

void apply_name(const ThreadSpec& spec, RtSystem& system, RtReport& report) {
  // Linux takes 15 characters plus the terminator; the table is checked for that at compile time,
  // a hand-built spec is cut.
  char name[kMaxThreadNameChars + 1] = {};
  spec.name.copy(name, kMaxThreadNameChars);
  const int err = system.set_name(name);
  if (err != 0)
    report.missing.push_back("thread name " + std::string(name) + ": " + error_text(err));
}

void prefault_stack_report(std::size_t kib, const std::string& whose, RtReport& report) {
  if (kib == 0) return;
  const std::size_t touched_kib = prefault_stack(kib);
  const std::string label = "stack prefault " + std::to_string(kib) + " KiB for " + whose;
  if (touched_kib >= kib) {
    report.granted.push_back(label);
  } else {
    report.missing.push_back(label + ": only " + std::to_string(touched_kib) +
                             " KiB of stack left below the caller");
  }
}

// Bytes of the calling thread's stack between its lowest address and `here` (the stack grows
// down on every Linux target we build for), or 0 if glibc cannot tell.
std::size_t stack_bytes_below(const void* here) {
  pthread_attr_t attr;
  if (pthread_getattr_np(pthread_self(), &attr) != 0) return 0;
  void* low = nullptr;
  std::size_t size = 0;
  const int err = pthread_attr_getstack(&attr, &low, &size);
  pthread_attr_destroy(&attr);
  if (err != 0 || low == nullptr) return 0;
  const auto here_addr = reinterpret_cast<std::uintptr_t>(here);
  const auto low_addr = reinterpret_cast<std::uintptr_t>(low);
  return here_addr > low_addr ? here_addr - low_addr : 0;
}

// noinline: the alloca'd block must belong to this frame, released when it returns.
[[gnu::noinline]] void touch_stack(std::size_t bytes) {
  auto* block = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += kPageBytes) block[i] = 0;
  if (bytes > 0) block[bytes - 1] = 0;
}

}  // namespace

void RtReport::merge(const RtReport& other) {
  granted.insert(granted.end(), other.granted.begin(), other.granted.end());
  missing.insert(missing.end(), other.missing.begin(), other.missing.end());
}

std::string RtReport::summary() const {
  auto join = [](const std::vector<std::string>& items) {
    std::string out;
    for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
    return out;
  };
  if (missing.empty()) return "real-time: all granted (" + join(granted) + ")";
  std::string line = "real-time: NOT granted: " + join(missing);
  line += granted.empty() ? "; nothing granted" : "; granted: " + join(granted);
  return line + "; running without real-time guarantees";
}

int LinuxRtSystem::lock_all_memory() { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; }

int LinuxRtSystem::set_scheduler(int policy, int priority) {
  sched_param param{};
  param.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), policy, &param);
}

int LinuxRtSystem::set_affinity(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<std::size_t>(cpu), &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
}

int LinuxRtSystem::set_name(const char* name) { return pthread_setname_np(pthread_self(), name); }

long LinuxRtSystem::rtprio_limit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_RTPRIO, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return -1;
  return static_cast<long>(limit.rlim_cur);
}

long long LinuxRtSystem::memlock_limit_bytes() {
  rlimit limit{};
  if (getrlimit(RLIMIT_MEMLOCK, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return -1;
  return static_cast<long long>(limit.rlim_cur);
}

RtReport setup_process(const ProcessRtOptions& options, RtSystem& system) {
  RtReport report;
  if (options.lock_memory) {
    const int err = system.lock_all_memory();
    if (err == 0) {
      report.granted.push_back("mlockall");
    } else {
      report.missing.push_back("mlockall: " + error_text(err) +
                               " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity; RLIMIT_MEMLOCK is " +
                               limit_text(system.memlock_limit_bytes()) + " bytes)");
    }
  }
  prefault_stack_report(options.stack_prefault_kib, "main", report);
  return report;
}

RtReport apply_thread_spec(const ThreadSpec& spec, RtSystem& system,
                           std::size_t stack_prefault_kib) {
  RtReport report;
  apply_name(spec, system, report);
  apply_scheduler(spec, system, report);
  apply_affinity(spec, system, report);
  prefault_stack_report(stack_prefault_kib, std::string(spec.name), report);
  return report;
}

std::size_t prefault_stack(std::size_t kib) {
  const unsigned char here = 0;
  const std::size_t below = stack_bytes_below(&here);
  const std::size_t usable = below > kStackMarginBytes ? below - kStackMarginBytes : 0;
  const std::size_t bytes = std::min(kib * kKiB, usable);
  touch_stack(bytes);
  return bytes / kKiB;
}

}  // namespace cmn::rt
