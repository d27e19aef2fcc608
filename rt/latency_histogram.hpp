#pragma once
// A fixed-bin histogram of durations (the control loop's wake-up latency), log-spaced from 1 us
// to 100 ms on the Renard R10 series (1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 per decade: ten
// bins a decade, every edge a round number of ns), plus one bin below 1 us and one at or above
// 100 ms. Trivially copyable and allocation-free, so the loop can publish it through a
// LatestSlot.
//
// Percentiles come from the bins, so they are upper bounds good to one bin (<= 26 % of the
// value): percentile_ns(q) is the upper edge of the bin holding the ceil(q * count)-th smallest
// sample, but never more than the largest sample seen (so percentile_ns(1.0) == max_ns()).
//
// Not thread-safe: one thread records; others read a copy.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "hal/types.hpp"

namespace cmn::rt {

using hal::TimeNs;

class LatencyHistogram {
 public:
  static constexpr std::size_t kDecades = 5;  // 1 us .. 100 ms
  static constexpr std::size_t kEdgeCount = kDecades * 10 + 1;
  static constexpr std::size_t kBinCount = kEdgeCount + 1;  // + below the first, above the last

  // Bin i (1 <= i < kBinCount - 1) holds [edge(i-1), edge(i)); bin 0 holds [0, 1 us); the last
  // bin holds [100 ms, inf).
  static constexpr std::array<TimeNs, kEdgeCount> kEdgesNs = [] {
    constexpr std::array<TimeNs, 10> kR10 = {1000, 1250, 1600, 2000, 2500,
                                             3150, 4000, 5000, 6300, 8000};
    std::array<TimeNs, kEdgeCount> edges{};
    TimeNs scale = 1;
    for (std::size_t d = 0; d < kDecades; ++d, scale *= 10) {
      for (std::size_t i = 0; i < 10; ++i) edges[d * 10 + i] = kR10[i] * scale;
    }
    edges[kEdgeCount - 1] = 1000 * scale;
    return edges;
  }();

  // Negative durations (a clock that woke early) count as 0.
  void record(TimeNs value_ns) noexcept {
    if (value_ns < 0) value_ns = 0;
    ++counts_[bin_of(value_ns)];
    ++count_;
    if (value_ns > max_ns_) max_ns_ = value_ns;
  }

  void reset() noexcept { *this = LatencyHistogram{}; }

  std::uint64_t count() const noexcept { return count_; }
  TimeNs max_ns() const noexcept { return max_ns_; }
  std::uint64_t bin_count(std::size_t bin) const noexcept { return counts_[bin]; }

  // q in [0, 1]; 0 when nothing was recorded.
  TimeNs percentile_ns(double q) const noexcept {
    if (count_ == 0) return 0;
    const double clamped_q = std::clamp(q, 0.0, 1.0);
    auto rank = static_cast<std::uint64_t>(std::ceil(clamped_q * static_cast<double>(count_)));
    rank = std::clamp<std::uint64_t>(rank, 1, count_);
    std::uint64_t seen = 0;
    for (std::size_t bin = 0; bin < kBinCount; ++bin) {
      seen += counts_[bin];
      if (seen >= rank) return std::min(upper_edge_ns(bin), max_ns_);
    }
    return max_ns_;
  }

  static constexpr std::size_t bin_of(TimeNs value_ns) noexcept {
    return static_cast<std::size_t>(std::upper_bound(kEdgesNs.begin(), kEdgesNs.end(), value_ns) -
                                    kEdgesNs.begin());
  }

 private:
  TimeNs upper_edge_ns(std::size_t bin) const noexcept {
    return bin < kEdgeCount ? kEdgesNs[bin] : max_ns_;
  }

  std::array<std::uint64_t, kBinCount> counts_{};
  std::uint64_t count_ = 0;
  TimeNs max_ns_ = 0;
};

static_assert(LatencyHistogram::kEdgesNs.front() == 1'000);
static_assert(LatencyHistogram::kEdgesNs.back() == 100'000'000);
static_assert(LatencyHistogram::bin_of(999) == 0 && LatencyHistogram::bin_of(1'000) == 1);

}  // namespace cmn::rt
