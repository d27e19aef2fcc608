#pragma once
// The service watchdog's interval as systemd exports it (WatchdogSec= -> WATCHDOG_USEC, and
// WATCHDOG_PID naming the process it is meant for), and the supervisor's ping period from it.

#include <sys/types.h>

#include <chrono>
#include <optional>

namespace cmn {

// The interval when the watchdog is on for process `self`: WATCHDOG_USEC a positive integer, and
// WATCHDOG_PID unset or equal to `self` (a child that inherited the environment must not ping
// for its parent, as sd_watchdog_enabled(3) checks). The arguments are the variables' values,
// nullptr when unset.
std::optional<std::chrono::microseconds> parse_watchdog_interval(const char* watchdog_usec, const char* watchdog_pid,
                                                                 pid_t self);
// The same from this process's environment.
std::optional<std::chrono::microseconds> watchdog_interval_from_environment();

// How often the supervisor checks and pings: the configured rate's period, or half the watchdog
// interval if that is shorter (sd_watchdog_enabled(3): ping at least every half interval).
std::chrono::microseconds ping_period(double rate_hz, std::optional<std::chrono::microseconds> watchdog);

}  // namespace cmn
