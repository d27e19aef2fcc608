// hal::LatestSlot, the one latest-value seqlock of hal and rt (rt/latest_slot.hpp re-exports
// it): versions, scratch-copy semantics (`out` is only ever written with a complete value) and
// concurrent readers. Merges the former hal/sim SeqlockSlot tests and rt's LatestSlot tests.
#include "hal/latest_slot.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <memory>
#include <thread>

#include "hal/types.hpp"

namespace cmn::hal {
namespace {

struct Small {
  std::int32_t a = 0;
  std::int32_t b = 0;
};

TEST(HalLatestSlot, ReportsEmptyNewAndUnchangedWithVersions) {
  LatestSlot<Small> slot;
  Small out{-1, -1};
  std::uint64_t seen = LatestSlot<Small>::kNoVersion;
  EXPECT_EQ(slot.read(out, seen), SlotRead::kEmpty);
  EXPECT_EQ(out.a, -1) << "out must be untouched when the slot is empty";
  EXPECT_EQ(slot.version(), 0u);

  slot.write({1, 2});
  EXPECT_EQ(slot.version(), 1u);
  ASSERT_EQ(slot.read(out, seen), SlotRead::kNew);
  EXPECT_EQ(seen, 1u);
  EXPECT_EQ(out.a, 1);
  EXPECT_EQ(out.b, 2);

  out = {-7, -7};
  EXPECT_EQ(slot.read(out, seen), SlotRead::kUnchanged);
  EXPECT_EQ(out.a, -7) << "out must be untouched when nothing is new";

  slot.write({3, 4});
  slot.write({5, 6});  // the reader only ever sees the latest
  ASSERT_EQ(slot.read(out, seen), SlotRead::kNew);
  EXPECT_EQ(seen, 3u);
  EXPECT_EQ(out.a, 5);
  EXPECT_EQ(slot.version(), 3u) << "the version counts the writes";

  // Another reader, with its own version, still gets the value.
  Small other;
  std::uint64_t other_seen = 0;
  ASSERT_EQ(slot.read(other, other_seen), SlotRead::kNew);
  EXPECT_EQ(other.b, 6);
  EXPECT_EQ(slot.contended_reads(), 0u);
}

// For readers that keep no version (the HAL's rt_read / rt_latest_scan): always the latest.
TEST(HalLatestSlot, ReadLatestIgnoresWhatTheReaderSawBefore) {
  LatestSlot<Small> slot;
  Small out{-1, -1};
  EXPECT_EQ(slot.read_latest(out), SlotRead::kEmpty);
  EXPECT_EQ(out.a, -1);
  slot.write({1, 2});
  ASSERT_EQ(slot.read_latest(out), SlotRead::kNew);
  out = {};
  ASSERT_EQ(slot.read_latest(out), SlotRead::kNew) << "never kUnchanged";
  EXPECT_EQ(out.b, 2);
}

// Sizes that are not a multiple of the 8-byte copy word: the tail must round-trip exactly.
TEST(HalLatestSlot, RoundTripsOddSizedValues) {
  struct Odd {
    std::array<unsigned char, 13> bytes;
  };
  static_assert(sizeof(Odd) == 13);
  LatestSlot<Odd> slot;
  Odd in{};
  for (std::size_t i = 0; i < in.bytes.size(); ++i) {
    in.bytes[i] = static_cast<unsigned char>(0xF0 + i);
  }
  slot.write(in);
  Odd out{};
  std::uint64_t seen = 0;
  ASSERT_EQ(slot.read(out, seen), SlotRead::kNew);
  EXPECT_EQ(out.bytes, in.bytes);

  struct Tiny {
    std::uint8_t v;
  };
  LatestSlot<Tiny> tiny;
  tiny.write({0xAB});
  Tiny t{0};
  ASSERT_EQ(tiny.read_latest(t), SlotRead::kNew);
  EXPECT_EQ(t.v, 0xAB);
}

TEST(HalLatestSlot, CarriesAWholeScanSample) {
  auto slot = std::make_unique<LatestSlot<ScanSample>>();
  auto in = std::make_unique<ScanSample>();
  in->stamp_ns = 42;
  in->beams = kMaxScanBeams;
  for (std::size_t i = 0; i < kMaxScanBeams; ++i) {
    in->angles_rad[i] = static_cast<float>(i) * 0.001f;
    in->ranges_m[i] = 1.0f + static_cast<float>(i);
  }
  slot->write(*in);
  auto out = std::make_unique<ScanSample>();
  std::uint64_t seen = 0;
  ASSERT_EQ(slot->read(*out, seen), SlotRead::kNew);
  EXPECT_EQ(out->stamp_ns, 42);
  EXPECT_EQ(out->beams, kMaxScanBeams);
  EXPECT_EQ(out->ranges_m, in->ranges_m);
  EXPECT_EQ(out->angles_rad, in->angles_rad);
}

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

// One writer, two readers back to back on a small value, as the physics thread and the control
// + worker threads: no torn value, never backwards, the last value at the end.
TEST(HalLatestSlot, ConcurrentReadersOfASmallValueNeverSeeATornOne) {
  LatestSlot<Block> slot;
  std::atomic<bool> done{false};
  std::atomic<int> torn{0};
  std::atomic<std::uint64_t> reads{0};
  auto reader = [&] {
    std::uint64_t last = 0;
    while (!done.load(std::memory_order_acquire)) {
      Block b;
      if (slot.read_latest(b) != SlotRead::kNew) continue;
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
  ASSERT_EQ(slot.read_latest(last), SlotRead::kNew);
  EXPECT_EQ(last.words[0], 200000u);
  EXPECT_EQ(slot.version(), 200000u);
}

// 16 KiB, like a ScanSample, every field equal to the write's counter: a torn copy would mix two
// counters.
struct Stamped {
  std::array<std::uint64_t, 2048> fields;
};

// One writer, two readers, all at full speed: a reader never sees a torn value, never sees the
// counter go backwards, finds `out` exactly as it was after every kContended / kUnchanged, and
// sees the last value once the writer is done; every kContended is counted. Run under TSan too.
TEST(HalLatestSlot, ConcurrentReadersNeverSeeATornValue) {
#if defined(__SANITIZE_THREAD__)
  constexpr std::uint64_t kWrites = 5'000;  // every word access is instrumented: ~0.5 ms a write
#else
  constexpr std::uint64_t kWrites = 50'000;
#endif
  auto slot = std::make_unique<LatestSlot<Stamped>>();
  std::atomic<bool> writer_done{false};

  auto reader = [&](std::uint64_t& new_reads, std::uint64_t& contended) {
    auto out = std::make_unique<Stamped>();
    auto before = std::make_unique<Stamped>();
    std::uint64_t seen = 0;
    std::uint64_t last_counter = 0;
    for (;;) {
      const bool done = writer_done.load();
      *before = *out;
      const SlotRead r = slot->read(*out, seen);
      if (r == SlotRead::kNew) {
        ++new_reads;
        const std::uint64_t counter = out->fields[0];
        for (std::uint64_t f : out->fields) ASSERT_EQ(f, counter) << "torn read";
        ASSERT_GT(counter, last_counter);
        ASSERT_EQ(seen, counter) << "write k carries version k";
        last_counter = counter;
      } else {
        if (r == SlotRead::kContended) ++contended;
        ASSERT_EQ(std::memcmp(before.get(), out.get(), sizeof(Stamped)), 0)
            << "out was written by a read that returned " << static_cast<int>(r);
      }
      if (done && r != SlotRead::kContended) break;  // read once more after the last write
    }
    EXPECT_EQ(last_counter, kWrites);
  };

  std::uint64_t new_a = 0, contended_a = 0, new_b = 0, contended_b = 0;
  std::thread reader_a([&] { reader(new_a, contended_a); });
  std::thread reader_b([&] { reader(new_b, contended_b); });
  std::thread writer([&] {
    auto value = std::make_unique<Stamped>();
    for (std::uint64_t k = 1; k <= kWrites; ++k) {
      value->fields.fill(k);
      slot->write(*value);
      // A pause about as long as a read, so readers often start a copy just before the next
      // write begins: the overlap a broken sequence check would let through.
      std::atomic<int> spin{0};
      while (spin.fetch_add(1, std::memory_order_relaxed) < 500) {
      }
    }
    writer_done.store(true);
  });
  writer.join();
  reader_a.join();
  reader_b.join();
  EXPECT_GE(new_a, 1u);
  EXPECT_GE(new_b, 1u);
  EXPECT_EQ(slot->contended_reads(), contended_a + contended_b);
  RecordProperty("new_reads_a", static_cast<int>(new_a));
  RecordProperty("contended_a", static_cast<int>(contended_a));
}

}  // namespace
}  // namespace cmn::hal
