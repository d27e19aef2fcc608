#pragma once
// The latched contact / floor fault: a bumper, cliff or wheel-drop reading stops everything and
// stays latched after the sensor clears, until an explicit clear (a clear_fault command) while no
// sensor reports it any more (moteus fw/error.h: a fault that only a command clears).
//
// Threads: control thread only.

#include <cstdint>

#include "hal/types.hpp"
#include "rt/commands.hpp"

namespace cmn::rt {

inline std::uint32_t fault_flags_of(const hal::SafetyFlags& s) {
  return (s.bumper ? fault::kBumper : 0u) | (s.cliff ? fault::kCliff : 0u) |
         (s.wheel_drop ? fault::kWheelDrop : 0u);
}

class SafetyLatch {
 public:
  // Latches whatever the sensors report now; returns the flags that were newly latched.
  std::uint32_t rt_update(const hal::SafetyFlags& now) {
    const std::uint32_t reported = fault_flags_of(now);
    const std::uint32_t newly = reported & ~latched_;
    latched_ |= reported;
    return newly;
  }

  // Clears the latch unless a sensor still reports a fault; true when cleared.
  bool rt_try_clear(const hal::SafetyFlags& now) {
    if (now.any()) return false;
    latched_ = fault::kNone;
    return true;
  }

  bool latched() const { return latched_ != fault::kNone; }
  std::uint32_t flags() const { return latched_; }

 private:
  std::uint32_t latched_ = fault::kNone;
};

}  // namespace cmn::rt
