#include "daemon/notify/watchdog_interval.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <string_view>

namespace cmn {

namespace {

template <class T>
std::optional<T> parse_positive(const char* text) {
  if (text == nullptr) return std::nullopt;
  const std::string_view s(text);
  T value{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size() || value <= 0) return std::nullopt;
  return value;
}

}  // namespace

std::optional<std::chrono::microseconds> parse_watchdog_interval(const char* watchdog_usec, const char* watchdog_pid,
                                                                 pid_t self) {
  const auto usec = parse_positive<long long>(watchdog_usec);
  if (!usec) return std::nullopt;
  if (watchdog_pid != nullptr) {
    const auto pid = parse_positive<long long>(watchdog_pid);
    if (!pid || *pid != self) return std::nullopt;
  }
  return std::chrono::microseconds(*usec);
}

std::optional<std::chrono::microseconds> watchdog_interval_from_environment() {
  return parse_watchdog_interval(std::getenv("WATCHDOG_USEC"), std::getenv("WATCHDOG_PID"), ::getpid());
}

std::chrono::microseconds ping_period(double rate_hz, std::optional<std::chrono::microseconds> watchdog) {
  auto period = std::chrono::microseconds(static_cast<long long>(1e6 / rate_hz));
  if (watchdog) period = std::min(period, *watchdog / 2);
  return std::max(period, std::chrono::microseconds(1));
}

}  // namespace cmn
