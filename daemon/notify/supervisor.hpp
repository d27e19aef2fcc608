#pragma once
// The watchdog supervisor (docs/DESIGN.md §3: SCHED_OTHER, 2-10 Hz): it pings systemd's watchdog
// only while the process is really working, so a frozen control loop or a dead device ends in a
// watchdog restart instead of a robot that is "active (running)" and does nothing.
//
// Each check: the control loop's heartbeat counter has advanced since the last check, the
// worker's heartbeat (when watched) has advanced within its allowance of checks, and the
// devices-alive callable says yes -> WATCHDOG=1. Otherwise no ping, and one STATUS= line saying
// why, sent only when the reason changes (and one when it is healthy again). A hung worker also
// calls on_worker_hung once (cmnd halts the robot with it: a hung worker cannot relay anything,
// and the robot must not keep the last command's motion until systemd restarts the service).
//
// Threads: check_once() is the whole step, callable directly (tests step it without a clock);
// start() runs it on its own thread every ping_period() until stop(). The heartbeat is written by
// the control thread and only read here; devices_alive is called on the supervisor's thread and
// must be safe there (hal::Device::state() is callable from any thread).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "daemon/notify/notifier.hpp"

namespace cmn {

enum class SupervisorVerdict : std::uint8_t {
  kHealthy,      // pinged
  kLoopFrozen,   // the heartbeat did not advance: withheld
  kDevicesDown,  // devices_alive() said no: withheld
  kWorkerHung,   // the worker's heartbeat stood still for more than its allowance: withheld
};
const char* supervisor_verdict_name(SupervisorVerdict v);

class Supervisor {
 public:
  // `notifier` and `heartbeat` must outlive the supervisor. The first check needs the heartbeat
  // to have advanced past its value at construction.
  Supervisor(const Notifier& notifier, const std::atomic<std::uint64_t>& heartbeat,
             std::function<bool()> devices_alive, std::chrono::microseconds period);
  ~Supervisor();  // stops the thread
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Also watch the worker: hung once `heartbeat` has not advanced for more than
  // max_stalled_checks checks in a row; on_hung is called (on the supervisor's thread) the first
  // time. Before start(); `heartbeat` must outlive the supervisor.
  void watch_worker(const std::atomic<std::uint64_t>& heartbeat, int max_stalled_checks,
                    std::function<void()> on_hung);

  // One check; pings or withholds, and reports a change of verdict in STATUS=. Not to be called
  // while the thread runs (it owns the check state then).
  SupervisorVerdict check_once();

  // Checks every period on a new thread until stop(). Throws std::logic_error if already started.
  void start();
  void stop();  // idempotent; returns after the thread has ended

  std::chrono::microseconds period() const { return period_; }

 private:
  void run();
  bool check_worker();  // false once the worker is hung
  std::string reason_text(SupervisorVerdict v) const;

  const Notifier& notifier_;
  const std::atomic<std::uint64_t>& heartbeat_;
  std::function<bool()> devices_alive_;
  const std::chrono::microseconds period_;

  const std::atomic<std::uint64_t>* worker_heartbeat_ = nullptr;
  int worker_max_stalled_checks_ = 0;
  std::function<void()> on_worker_hung_;

  // Check state: the caller of check_once(), or the thread while it runs.
  std::uint64_t last_heartbeat_;
  std::uint64_t last_worker_heartbeat_ = 0;
  int worker_stalled_checks_ = 0;
  bool worker_hung_ = false;  // latched: a worker that hung once is not trusted again
  SupervisorVerdict last_verdict_ = SupervisorVerdict::kHealthy;

  std::mutex mutex_;  // guards stop_requested_ for the condition variable
  std::condition_variable wake_;
  bool stop_requested_ = false;
  std::thread thread_;
};

}  // namespace cmn
