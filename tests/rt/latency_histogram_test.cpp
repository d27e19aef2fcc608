#include "rt/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <type_traits>

namespace cmn::rt {
namespace {

using H = LatencyHistogram;

TEST(RtLatencyHistogram, EdgesAreLogSpacedRoundNumbers) {
  EXPECT_EQ(H::kEdgesNs[0], 1'000);
  EXPECT_EQ(H::kEdgesNs[1], 1'250);
  EXPECT_EQ(H::kEdgesNs[10], 10'000);
  EXPECT_EQ(H::kEdgesNs[25], 315'000);
  EXPECT_EQ(H::kEdgesNs[H::kEdgeCount - 1], 100'000'000);
  for (std::size_t i = 1; i < H::kEdgeCount; ++i) {
    EXPECT_GT(H::kEdgesNs[i], H::kEdgesNs[i - 1]);
    const double ratio =
        static_cast<double>(H::kEdgesNs[i]) / static_cast<double>(H::kEdgesNs[i - 1]);
    EXPECT_LE(ratio, 1.28) << i;  // one bin is at most ~26 % wide
  }
  EXPECT_TRUE(std::is_trivially_copyable_v<H>);
}

TEST(RtLatencyHistogram, ValuesLandInTheirBins) {
  H h;
  h.record(0);
  h.record(-5);     // early wake-up counts as 0
  h.record(999);    // below 1 us
  h.record(1'000);  // first log bin [1 us, 1.25 us)
  h.record(1'249);
  h.record(100'000'000);  // overflow bin
  h.record(3'000'000'000);
  EXPECT_EQ(h.bin_count(0), 3u);
  EXPECT_EQ(h.bin_count(1), 2u);
  EXPECT_EQ(h.bin_count(H::kBinCount - 1), 2u);
  EXPECT_EQ(h.count(), 7u);
  EXPECT_EQ(h.max_ns(), 3'000'000'000);
}

TEST(RtLatencyHistogram, PercentilesAreBinUpperEdgesCappedByMax) {
  H h;
  EXPECT_EQ(h.percentile_ns(0.5), 0);  // empty
  // 1000 samples: 900 at 2.2 us, 90 at 45 us, 9 at 700 us, 1 at 12 ms.
  for (int i = 0; i < 900; ++i) h.record(2'200);
  for (int i = 0; i < 90; ++i) h.record(45'000);
  for (int i = 0; i < 9; ++i) h.record(700'000);
  h.record(12'000'000);
  EXPECT_EQ(h.percentile_ns(0.50), 2'500);      // bin [2 us, 2.5 us)
  EXPECT_EQ(h.percentile_ns(0.90), 2'500);      // the 900th sample is still 2.2 us
  EXPECT_EQ(h.percentile_ns(0.99), 50'000);     // 990th: bin [40 us, 50 us)
  EXPECT_EQ(h.percentile_ns(0.999), 800'000);   // 999th: bin [630 us, 800 us)
  EXPECT_EQ(h.percentile_ns(1.0), 12'000'000);  // capped by the max, not the 12.5 ms edge
  EXPECT_EQ(h.max_ns(), 12'000'000);
}

TEST(RtLatencyHistogram, PercentileNeverExceedsTheMaxInsideOneBin) {
  H h;
  h.record(3'300);  // bin [3.15 us, 4 us)
  EXPECT_EQ(h.percentile_ns(0.5), 3'300);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.max_ns(), 0);
}

}  // namespace
}  // namespace cmn::rt
