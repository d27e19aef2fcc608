// SeqlockSlot: the simulator backend's private latest-value hand-off.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "hal/sim/seqlock_slot.hpp"

namespace cmn::hal::sim {
namespace {

// Every field holds the same number, so a torn copy shows as a mismatch. 37 bytes: the last
// word is partial.
struct Block {
  std::array<std::uint64_t, 4> words{};
  std::uint8_t tail = 0;
  bool consistent() const {
    for (const std::uint64_t w : words) {
      if (w != words[0]) return false;
    }
    return tail == static_cast<std::uint8_t>(words[0]);
  }
};

Block block_of(std::uint64_t n) {
  Block b;
  b.words.fill(n);
  b.tail = static_cast<std::uint8_t>(n);
  return b;
}

TEST(SimBackendSlot, EmptyUntilTheFirstWriteThenTheLatest) {
  SeqlockSlot<Block> slot;
  Block out = block_of(99);
  EXPECT_FALSE(slot.has_value());
  EXPECT_FALSE(slot.try_read(out));
  slot.write(block_of(1));
  slot.write(block_of(2));
  ASSERT_TRUE(slot.try_read(out));
  EXPECT_EQ(out.words[3], 2u);
  EXPECT_EQ(out.tail, 2u);
  EXPECT_EQ(slot.writes(), 2u);
}

// One writer, two readers, as the physics thread and the control + worker threads.
TEST(SimBackendSlot, ConcurrentReadersNeverSeeATornValue) {
  SeqlockSlot<Block> slot;
  std::atomic<bool> done{false};
  std::atomic<int> torn{0};
  std::atomic<std::uint64_t> reads{0};
  auto reader = [&] {
    std::uint64_t last = 0;
    while (!done.load(std::memory_order_acquire)) {
      Block b;
      if (!slot.try_read(b)) continue;
      if (!b.consistent() || b.words[0] < last) torn.fetch_add(1);
      last = b.words[0];
      reads.fetch_add(1, std::memory_order_relaxed);
    }
  };
  std::thread r1(reader), r2(reader);
  for (std::uint64_t n = 1; n <= 200000; ++n) slot.write(block_of(n));
  while (reads.load() < 1000) std::this_thread::yield();  // the readers really ran
  done.store(true, std::memory_order_release);
  r1.join();
  r2.join();
  EXPECT_EQ(torn.load(), 0);
  Block last;
  ASSERT_TRUE(slot.try_read(last));
  EXPECT_EQ(last.words[0], 200000u);
}

}  // namespace
}  // namespace cmn::hal::sim
