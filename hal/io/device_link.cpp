#include "hal/io/device_link.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "hal/devices.hpp"

namespace cmn::hal {

TimeNs monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000 + static_cast<TimeNs>(ts.tv_nsec);
}

namespace {

TimeNs ns_of(double s) { return static_cast<TimeNs>(std::llround(s * 1e9)); }

const LinkTiming& validated(const std::string& name, const LinkTiming& t) {
  const auto bad = [&](const std::string& what) { throw std::invalid_argument(name + ": " + what); };
  if (!(std::isfinite(t.silence_timeout_s) && t.silence_timeout_s > 0.0)) bad("silence timeout must be > 0 s");
  if (!(std::isfinite(t.reconnect_min_s) && t.reconnect_min_s > 0.0)) bad("reconnect back-off must be > 0 s");
  if (!(std::isfinite(t.reconnect_max_s) && t.reconnect_max_s >= t.reconnect_min_s))
    bad("the longest reconnect back-off must be at least the shortest");
  if (t.tick_period_ms < 1 || t.tick_period_ms > 100) bad("tick period must be in [1, 100] ms");
  return t;
}

}  // namespace

DeviceLink::DeviceLink(std::string name, LinkSession& session, LinkTiming timing,
                       std::function<void()> on_thread_start)
    : name_(std::move(name)),
      session_(session),
      timing_(validated(name_, timing)),
      on_thread_start_(std::move(on_thread_start)),
      silence_ns_(ns_of(timing_.silence_timeout_s)) {
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw HalError(name_ + ": eventfd: " + std::strerror(errno));
  set_fault("not started");
}

DeviceLink::~DeviceLink() {
  stop();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void DeviceLink::connect_now() {
  if (running_.load()) return;
  if (connected_.load()) return;
  session_fd_ = session_.connect();  // throws
  connected_.store(true, std::memory_order_release);
  connects_.fetch_add(1, std::memory_order_relaxed);
  set_fault("connected, no data yet");
}

void DeviceLink::start() {
  if (running_.load()) return;
  if (!connected_.load()) connect_now();
  stop_requested_.store(false);
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void DeviceLink::stop() noexcept {
  if (thread_.joinable()) {
    stop_requested_.store(true, std::memory_order_release);
    wake();
    thread_.join();
  }
  running_.store(false, std::memory_order_release);
  if (connected_.load()) {
    session_.disconnect();
    connected_.store(false, std::memory_order_release);
    session_fd_ = -1;
  }
  try {
    set_fault("stopped");
  } catch (...) {
  }
}

DeviceState DeviceLink::state() const noexcept {
  if (!running_.load(std::memory_order_acquire)) {
    return connected_.load(std::memory_order_acquire) ? DeviceState::kOpen : DeviceState::kClosed;
  }
  if (failed_.load(std::memory_order_acquire)) return DeviceState::kFailed;
  if (!connected_.load(std::memory_order_acquire)) return DeviceState::kStale;
  const TimeNs last = session_.last_valid_ns();
  if (last == 0 || monotonic_now_ns() - last > silence_ns_) return DeviceState::kStale;
  return DeviceState::kRunning;
}

std::string DeviceLink::fault() const {
  const DeviceState s = state();
  std::lock_guard<std::mutex> lock(fault_mutex_);
  if (s == DeviceState::kRunning) return "";
  if (s == DeviceState::kStale && connected_.load() && !failed_.load()) {
    const TimeNs last = session_.last_valid_ns();
    return last == 0 ? "connected, no valid packet yet"
                     : "no valid packet for " +
                           std::to_string((monotonic_now_ns() - last) / 1'000'000) + " ms";
  }
  return fault_;
}

void DeviceLink::fail(const std::string& why) {
  set_fault(why);
  failed_.store(true, std::memory_order_release);
}

void DeviceLink::clear_fault() {
  failed_.store(false, std::memory_order_release);
}

void DeviceLink::request_reconnect(const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(fault_mutex_);
    reconnect_why_ = why;
  }
  reconnect_requested_.store(true, std::memory_order_release);
  wake();
}

void DeviceLink::set_fault(const std::string& why) {
  std::lock_guard<std::mutex> lock(fault_mutex_);
  fault_ = why;
}

void DeviceLink::wake() noexcept {
  const std::uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
}

void DeviceLink::drop(const std::string& why) noexcept {
  // The reason before the state: whoever sees the link disconnected reads why, not the fault of
  // its last connect (tools/test-arm64 caught that window under qemu).
  try {
    set_fault(why + "; reconnecting");
  } catch (...) {
  }
  if (connected_.load()) {
    session_.disconnect();
    session_fd_ = -1;
    losses_.fetch_add(1, std::memory_order_relaxed);
    connected_.store(false, std::memory_order_release);
  }
  backoff_s_ = backoff_s_ == 0.0 ? timing_.reconnect_min_s : std::min(backoff_s_ * 2.0, timing_.reconnect_max_s);
  next_attempt_ns_ = monotonic_now_ns() + ns_of(backoff_s_);
}

bool DeviceLink::try_connect(TimeNs now_ns) {
  if (now_ns < next_attempt_ns_) return false;
  try {
    session_fd_ = session_.connect();
  } catch (const std::exception& e) {
    set_fault(std::string(e.what()) + "; retrying");
    backoff_s_ = std::min(std::max(backoff_s_ * 2.0, timing_.reconnect_min_s), timing_.reconnect_max_s);
    next_attempt_ns_ = now_ns + ns_of(backoff_s_);
    return false;
  }
  connected_.store(true, std::memory_order_release);
  connects_.fetch_add(1, std::memory_order_relaxed);
  set_fault("reconnected, no data yet");
  return true;
}

void DeviceLink::run() noexcept {
  if (on_thread_start_) on_thread_start_();
  while (!stop_requested_.load(std::memory_order_acquire)) {
    try {
      const TimeNs now = monotonic_now_ns();
      if (reconnect_requested_.exchange(false)) {
        std::string why;
        {
          std::lock_guard<std::mutex> lock(fault_mutex_);
          why = reconnect_why_;
        }
        drop(why);
      }
      if (!connected_.load() && !try_connect(now)) {
        pollfd w{wake_fd_, POLLIN, 0};
        const TimeNs wait_ns = std::max<TimeNs>(next_attempt_ns_ - now, 1'000'000);
        (void)::poll(&w, 1, static_cast<int>(std::min<TimeNs>(wait_ns / 1'000'000, 100)));
        std::uint64_t drain = 0;
        (void)!::read(wake_fd_, &drain, sizeof drain);
        continue;
      }
      pollfd fds[2] = {{session_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
      const int r = ::poll(fds, 2, timing_.tick_period_ms);
      if (r < 0 && errno != EINTR) {
        drop(std::string("poll: ") + std::strerror(errno));
        continue;
      }
      if (fds[1].revents != 0) {
        std::uint64_t drain = 0;
        (void)!::read(wake_fd_, &drain, sizeof drain);
      }
      const TimeNs t = monotonic_now_ns();
      std::string why;
      if (fds[0].revents != 0 && !session_.on_readable(t, why)) {
        drop(why.empty() ? "the device is gone" : why);
        continue;
      }
      if (!session_.on_tick(t, why)) {
        drop(why.empty() ? "the link was reset" : why);
        continue;
      }
      if (session_.last_valid_ns() != 0) backoff_s_ = 0.0;  // a healthy link resets the back-off
    } catch (const std::exception& e) {
      drop(std::string("internal error: ") + e.what());
    }
  }
}

}  // namespace cmn::hal
