#pragma once
// The deadman rule of every hal::Base (hal/devices.hpp): a twist stands for at most the base's
// twist timeout after it was sent; once it is older, the base applies zero until the next twist.
// For a driver whose firmware has no such timeout (and for the simulator and the mock), this is
// the driver-side implementation: whoever applies twists to the wheels passes each one through
// rt_filter() with the time it applies it at.
//
// The timeout is a parameter of the base, twist_timeout_s, default 0.1 s (10 periods of the
// control loop at 100 Hz), in [kMinTwistTimeoutS, kMaxTwistTimeoutS]: long enough for a loop at
// its slowest rate (50 Hz) to miss a period, short enough that a robot at 0.7 m/s drives at most
// 0.35 m blind. Whoever configures the base also checks it against the control period (at least
// two periods), since only it knows the rate.
//
// Not latched: the next twist drives again (a control thread that recovers resumes; deciding
// whether it may is the control loop's job, not the base's).
//
// Threads: rt_filter() from one thread (the one applying twists: a physics step, a driver's
// keep-alive or write thread); trips(), last_trip_ns() and timeout_ns() from any thread. Nothing
// allocates, locks, blocks or throws after construction.

#include <atomic>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "hal/types.hpp"

namespace cmn::hal {

inline constexpr double kDefaultTwistTimeoutS = 0.1;
inline constexpr double kMinTwistTimeoutS = 0.02;
inline constexpr double kMaxTwistTimeoutS = 0.5;

// Throws std::invalid_argument "<key> = <value>: must be in [0.02, 0.5] s" (configure time).
inline void require_twist_timeout_s(double timeout_s, const std::string& key) {
  if (std::isfinite(timeout_s) && timeout_s >= kMinTwistTimeoutS &&
      timeout_s <= kMaxTwistTimeoutS) {
    return;
  }
  throw std::invalid_argument(key + " = " + std::to_string(timeout_s) + ": must be in [" +
                              std::to_string(kMinTwistTimeoutS) + ", " +
                              std::to_string(kMaxTwistTimeoutS) + "] s");
}

class Deadman {
 public:
  // Throws std::invalid_argument (require_twist_timeout_s) naming `key`.
  explicit Deadman(double twist_timeout_s = kDefaultTwistTimeoutS,
                   const std::string& key = "twist_timeout_s")
      : timeout_ns_(checked_ns(twist_timeout_s, key)) {}

  // The twist to apply at now_ns when `posted`, sent at posted_ns, is the latest twist: `posted`
  // while now_ns - posted_ns <= the timeout, else zero. The first time a non-zero twist is found
  // lapsed counts one trip (stamped now_ns); a lapsed zero twist stopped nothing and is not a
  // trip.
  Twist rt_filter(const Twist& posted, TimeNs posted_ns, TimeNs now_ns) noexcept {
    if (!lapsed(posted_ns, now_ns)) return posted;
    if (posted_ns != lapse_handled_for_ns_) {
      lapse_handled_for_ns_ = posted_ns;
      if (posted.linear_mps != 0.0 || posted.angular_radps != 0.0) {
        last_trip_ns_.store(now_ns, std::memory_order_relaxed);
        trips_.fetch_add(1, std::memory_order_release);
      }
    }
    return {};
  }

  // Whether a twist sent at posted_ns no longer stands at now_ns.
  bool lapsed(TimeNs posted_ns, TimeNs now_ns) const noexcept {
    return now_ns - posted_ns > timeout_ns_;
  }
  // The end of the time a twist sent at posted_ns stands for.
  TimeNs expiry_ns(TimeNs posted_ns) const noexcept { return posted_ns + timeout_ns_; }
  TimeNs timeout_ns() const noexcept { return timeout_ns_; }
  double timeout_s() const noexcept { return static_cast<double>(timeout_ns_) * 1e-9; }
  // Any thread: how often a non-zero twist lapsed, and when the latest did (0: never).
  std::uint64_t trips() const noexcept { return trips_.load(std::memory_order_acquire); }
  TimeNs last_trip_ns() const noexcept {
    return trips() == 0 ? 0 : last_trip_ns_.load(std::memory_order_relaxed);
  }

 private:
  static TimeNs checked_ns(double timeout_s, const std::string& key) {
    require_twist_timeout_s(timeout_s, key);
    return static_cast<TimeNs>(std::llround(timeout_s * 1e9));
  }

  TimeNs timeout_ns_;
  TimeNs lapse_handled_for_ns_ = -1;  // the rt_filter thread only
  std::atomic<std::uint64_t> trips_{0};
  std::atomic<TimeNs> last_trip_ns_{0};
};

}  // namespace cmn::hal
