#pragma once
// The stop that does not wait for anyone: any thread (the status thread for an operator's
// `stop`, the main thread on SIGTERM, the supervisor when the worker hangs) sets a bit here, and
// the control thread reads it once per period (rt::ControlStep::rt_step's external_stop): within
// one period the active command ends cancelled, the twist is zero and motion commands are
// refused. Nothing is queued, so a full command queue or a busy worker cannot delay it.
//
//   operator stop: latched until clear_operator_stop() (a privileged `resume`);
//   halt:          the daemon is shutting down or a thread it depends on is dead; never cleared.
//
// Threads: every member from any thread; lock-free, never blocks or allocates.

#include <atomic>
#include <cstdint>

#include "rt/commands.hpp"

namespace cmn::rt {

class StopSignal {
 public:
  void request_operator_stop() noexcept { flags_.fetch_or(fault::kOperatorStop, std::memory_order_release); }
  void clear_operator_stop() noexcept { flags_.fetch_and(~fault::kOperatorStop, std::memory_order_release); }
  void request_halt() noexcept { flags_.fetch_or(fault::kHalt, std::memory_order_release); }

  // fault::kOperatorStop and / or fault::kHalt, or kNone.
  std::uint32_t flags() const noexcept { return flags_.load(std::memory_order_acquire); }

 private:
  std::atomic<std::uint32_t> flags_{fault::kNone};
};

}  // namespace cmn::rt
