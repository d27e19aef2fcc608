#pragma once
// What a motion controller reports each control period.

#include <cstdint>

namespace cmn::rt {

enum class MotionStatus : std::uint8_t {
  kRunning,  // keep calling rt_update
  kDone,     // reached its goal (or deadline, for a timed twist); the output is zero
  kTimeout,  // ran out of time before reaching its goal; the output is zero
};

}  // namespace cmn::rt
