#include "rt/latest_slot.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "hal/types.hpp"

namespace cmn::rt {
namespace {

struct Small {
  std::int32_t a = 0;
  std::int32_t b = 0;
};

TEST(RtLatestSlot, ReportsEmptyNewAndUnchangedWithVersions) {
  LatestSlot<Small> slot;
  Small out{-1, -1};
  std::uint64_t seen = LatestSlot<Small>::kNoVersion;
  EXPECT_EQ(slot.read(out, seen), SlotRead::kEmpty);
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

  // Another reader, with its own version, still gets the value.
  Small other;
  std::uint64_t other_seen = 0;
  ASSERT_EQ(slot.read(other, other_seen), SlotRead::kNew);
  EXPECT_EQ(other.b, 6);
}

// A size that is not a multiple of the 8-byte copy word: the tail must round-trip exactly.
TEST(RtLatestSlot, RoundTripsAnOddSizedValue) {
  struct Odd {
    std::array<unsigned char, 13> bytes;
  };
  static_assert(sizeof(Odd) == 13);
  LatestSlot<Odd> slot;
  Odd in{};
  for (std::size_t i = 0; i < in.bytes.size(); ++i)
    in.bytes[i] = static_cast<unsigned char>(0xF0 + i);
  slot.write(in);
  Odd out{};
  std::uint64_t seen = 0;
  ASSERT_EQ(slot.read(out, seen), SlotRead::kNew);
  EXPECT_EQ(out.bytes, in.bytes);
}

TEST(RtLatestSlot, CarriesAWholeScanSample) {
  auto slot = std::make_unique<LatestSlot<hal::ScanSample>>();
  auto in = std::make_unique<hal::ScanSample>();
  in->stamp_ns = 42;
  in->beams = hal::kMaxScanBeams;
  for (std::size_t i = 0; i < hal::kMaxScanBeams; ++i) {
    in->angles_rad[i] = static_cast<float>(i) * 0.001f;
    in->ranges_m[i] = 1.0f + static_cast<float>(i);
  }
  slot->write(*in);
  auto out = std::make_unique<hal::ScanSample>();
  std::uint64_t seen = 0;
  ASSERT_EQ(slot->read(*out, seen), SlotRead::kNew);
  EXPECT_EQ(out->stamp_ns, 42);
  EXPECT_EQ(out->beams, hal::kMaxScanBeams);
  EXPECT_EQ(out->ranges_m, in->ranges_m);
  EXPECT_EQ(out->angles_rad, in->angles_rad);
}

// 16 KiB, like a hal::ScanSample, every field equal to the write's counter: a torn copy would
// mix two counters.
struct Stamped {
  std::array<std::uint64_t, 2048> fields;
};

// One writer, two readers, all at full speed: a reader never sees a torn value, never sees the
// counter go backwards, and sees the last value once the writer is done. Run under TSan too.
TEST(RtLatestSlot, ConcurrentReadersNeverSeeATornValue) {
#if defined(__SANITIZE_THREAD__)
  constexpr std::uint64_t kWrites = 5'000;  // every word access is instrumented: ~0.5 ms a write
#else
  constexpr std::uint64_t kWrites = 50'000;
#endif
  auto slot = std::make_unique<LatestSlot<Stamped>>();
  std::atomic<bool> writer_done{false};

  auto reader = [&](std::uint64_t& new_reads, std::uint64_t& contended) {
    auto out = std::make_unique<Stamped>();
    std::uint64_t seen = 0;
    std::uint64_t last_counter = 0;
    for (;;) {
      const bool done = writer_done.load();
      const SlotRead r = slot->read(*out, seen);
      if (r == SlotRead::kContended) ++contended;
      if (r == SlotRead::kNew) {
        ++new_reads;
        const std::uint64_t counter = out->fields[0];
        for (std::uint64_t f : out->fields) ASSERT_EQ(f, counter) << "torn read";
        ASSERT_GT(counter, last_counter);
        ASSERT_EQ(seen, counter) << "write k carries version k";
        last_counter = counter;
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
  RecordProperty("new_reads_a", static_cast<int>(new_a));
  RecordProperty("contended_a", static_cast<int>(contended_a));
}

}  // namespace
}  // namespace cmn::rt
