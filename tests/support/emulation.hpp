#pragma once
// Tests under a user-mode emulator: tools/test-arm64 runs the arm64 build's tests under
// qemu-user-static with CMN_UNDER_EMULATION set (the arm64-release test preset sets it). What
// cannot work there (real-time scheduling that qemu does not pass on, real-time pacing that an
// emulator several times slower than the board cannot keep) skips with the reason, never silently.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace cmn::testing {

// The emulator's name ("qemu-aarch64"), or empty when the tests run natively.
inline std::string emulator_name() {
  const char* name = std::getenv("CMN_UNDER_EMULATION");
  return name != nullptr ? name : "";
}

}  // namespace cmn::testing

// In a TEST body: skips it under emulation, saying why.
#define CMN_SKIP_UNDER_EMULATION(reason)                                                   \
  do {                                                                                     \
    if (const std::string cmn_emulator = ::cmn::testing::emulator_name(); !cmn_emulator.empty()) \
      GTEST_SKIP() << "under emulation (" << cmn_emulator << "): " << (reason);            \
  } while (false)
