#include "hal/mock/mock_lifecycle.hpp"

#include <utility>

namespace cmn::hal::mock {
namespace {

std::string out_of_order(const std::string& device, const char* call, DeviceState s,
                         const char* needed) {
  return device + ": " + call + " called in state " + device_state_name(s) + "; " + needed;
}

}  // namespace

MockLifecycle::MockLifecycle(std::string name, ClockFn clock)
    : name_(std::move(name)), clock_(std::move(clock)) {}

void MockLifecycle::open() {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (s != DeviceState::kClosed) {
    throw HalError(out_of_order(name_, "open()", s, "close() it first"));
  }
  if (!open_error_.empty()) {
    const std::string reason = std::exchange(open_error_, std::string());
    throw HalError(name_ + ": " + reason);
  }
  lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
}

void MockLifecycle::start() {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (s != DeviceState::kOpen) {
    const char* needed = s == DeviceState::kClosed ? "call open() first" : "stop() it first";
    throw HalError(out_of_order(name_, "start()", s, needed));
  }
  session_.fetch_add(1, std::memory_order_acq_rel);
  lifecycle_.store(DeviceState::kRunning, std::memory_order_release);
}

void MockLifecycle::stop() noexcept {
  if (lifecycle_.load(std::memory_order_acquire) == DeviceState::kRunning) {
    lifecycle_.store(DeviceState::kOpen, std::memory_order_release);
  }
}

void MockLifecycle::close() noexcept {
  stop();
  lifecycle_.store(DeviceState::kClosed, std::memory_order_release);
  stale_.store(false, std::memory_order_release);
  failed_.store(false, std::memory_order_release);
}

DeviceState MockLifecycle::state() const noexcept {
  const DeviceState s = lifecycle_.load(std::memory_order_acquire);
  if (failed_.load(std::memory_order_acquire)) return DeviceState::kFailed;
  if (s == DeviceState::kRunning && stale_.load(std::memory_order_acquire)) {
    return DeviceState::kStale;
  }
  return s;
}

bool MockLifecycle::streaming() const noexcept {
  return lifecycle_.load(std::memory_order_acquire) == DeviceState::kRunning;
}
bool MockLifecycle::producing() const noexcept { return state() == DeviceState::kRunning; }
std::uint64_t MockLifecycle::session() const noexcept {
  return session_.load(std::memory_order_acquire);
}

TimeNs MockLifecycle::rt_replay_time() const noexcept {
  return producing() ? clock_() : frozen_ns_.load(std::memory_order_acquire);
}
TimeNs MockLifecycle::now_ns() const noexcept { return clock_(); }
const std::string& MockLifecycle::name() const noexcept { return name_; }

void MockLifecycle::fail_next_open(const std::string& reason) {
  open_error_ = reason.empty() ? std::string("injected open failure") : reason;
}

// Only the first of several injections freezes: the device stopped producing then.
void MockLifecycle::freeze() noexcept {
  if (producing()) frozen_ns_.store(clock_(), std::memory_order_release);
}

void MockLifecycle::go_stale(bool stale) noexcept {
  if (stale) freeze();
  stale_.store(stale, std::memory_order_release);
}

void MockLifecycle::fail() noexcept {
  freeze();
  failed_.store(true, std::memory_order_release);
}

}  // namespace cmn::hal::mock
