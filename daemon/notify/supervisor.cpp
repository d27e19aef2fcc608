#include "daemon/notify/supervisor.hpp"

#include <stdexcept>

namespace cmn {

const char* supervisor_verdict_name(SupervisorVerdict v) {
  switch (v) {
    case SupervisorVerdict::kHealthy: return "healthy";
    case SupervisorVerdict::kLoopFrozen: return "loop frozen";
    case SupervisorVerdict::kDevicesDown: return "devices down";
    case SupervisorVerdict::kWorkerHung: return "worker hung";
  }
  return "?";
}

Supervisor::Supervisor(const Notifier& notifier, const std::atomic<std::uint64_t>& heartbeat,
                       std::function<bool()> devices_alive, std::chrono::microseconds period)
    : notifier_(notifier),
      heartbeat_(heartbeat),
      devices_alive_(std::move(devices_alive)),
      period_(period),
      last_heartbeat_(heartbeat.load(std::memory_order_relaxed)) {}

Supervisor::~Supervisor() { stop(); }

std::string Supervisor::reason_text(SupervisorVerdict v) const {
  switch (v) {
    case SupervisorVerdict::kHealthy: return "watchdog: control loop and devices alive, pinging again";
    case SupervisorVerdict::kLoopFrozen:
      return "watchdog withheld: control loop heartbeat stuck at " + std::to_string(last_heartbeat_);
    case SupervisorVerdict::kDevicesDown: return "watchdog withheld: a device is not alive";
    case SupervisorVerdict::kWorkerHung:
      return "watchdog withheld, robot halted: worker heartbeat stuck at " + std::to_string(last_worker_heartbeat_);
  }
  return "?";
}

void Supervisor::watch_worker(const std::atomic<std::uint64_t>& heartbeat, int max_stalled_checks,
                              std::function<void()> on_hung) {
  if (thread_.joinable()) throw std::logic_error("watch_worker after start");
  worker_heartbeat_ = &heartbeat;
  worker_max_stalled_checks_ = max_stalled_checks < 1 ? 1 : max_stalled_checks;
  on_worker_hung_ = std::move(on_hung);
  last_worker_heartbeat_ = heartbeat.load(std::memory_order_relaxed);
}

bool Supervisor::check_worker() {
  if (worker_heartbeat_ == nullptr) return true;
  const std::uint64_t beat = worker_heartbeat_->load(std::memory_order_relaxed);
  worker_stalled_checks_ = beat == last_worker_heartbeat_ ? worker_stalled_checks_ + 1 : 0;
  last_worker_heartbeat_ = beat;
  if (!worker_hung_ && worker_stalled_checks_ > worker_max_stalled_checks_) {
    worker_hung_ = true;
    if (on_worker_hung_) on_worker_hung_();
  }
  return !worker_hung_;
}

SupervisorVerdict Supervisor::check_once() {
  // Relaxed: the counter is the only datum; nothing else is read through it.
  const std::uint64_t beat = heartbeat_.load(std::memory_order_relaxed);
  const bool advanced = beat != last_heartbeat_;
  last_heartbeat_ = beat;
  const bool worker_alive = check_worker();
  SupervisorVerdict verdict = SupervisorVerdict::kHealthy;
  if (!advanced) verdict = SupervisorVerdict::kLoopFrozen;
  else if (!worker_alive) verdict = SupervisorVerdict::kWorkerHung;
  else if (!devices_alive_()) verdict = SupervisorVerdict::kDevicesDown;

  if (verdict != last_verdict_) notifier_.status(reason_text(verdict));
  last_verdict_ = verdict;
  if (verdict == SupervisorVerdict::kHealthy) notifier_.watchdog();
  return verdict;
}

void Supervisor::start() {
  if (thread_.joinable()) throw std::logic_error("supervisor already started");
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = false;
  }
  thread_ = std::thread([this] { run(); });
}

void Supervisor::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Supervisor::run() {
  // Absolute deadlines, so the period does not stretch by the time a check takes; after a stall
  // (a suspended VM) the missed checks are skipped, not run in a burst that would read the
  // heartbeat as frozen.
  auto next = std::chrono::steady_clock::now();
  std::unique_lock lock(mutex_);
  while (!stop_requested_) {
    lock.unlock();
    check_once();
    lock.lock();
    next += period_;
    const auto now = std::chrono::steady_clock::now();
    if (next < now) next = now + period_;
    wake_.wait_until(lock, next, [this] { return stop_requested_; });
  }
}

}  // namespace cmn
