// rt's latest-value slot is the HAL's (hal/latest_slot.hpp, tested in
// tests/hal/latest_slot_test.cpp): this pins the re-export that rt and daemon code rely on.
#include "rt/latest_slot.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <type_traits>

namespace cmn::rt {
namespace {

struct Small {
  int a = 0;
};

TEST(RtLatestSlot, IsTheHalSlot) {
  static_assert(std::is_same_v<LatestSlot<Small>, hal::LatestSlot<Small>>);
  static_assert(std::is_same_v<SlotRead, hal::SlotRead>);
  LatestSlot<Small> slot;
  slot.write({3});
  Small out;
  std::uint64_t seen = LatestSlot<Small>::kNoVersion;
  ASSERT_EQ(slot.read(out, seen), SlotRead::kNew);
  EXPECT_EQ(out.a, 3);
}

}  // namespace
}  // namespace cmn::rt
