#pragma once
// A latest-value slot for one writer thread and any number of reader threads, without a lock:
// the writer never waits, a reader retries a bounded number of times while a write is in
// progress. The value is stored as 64-bit atomic words (acquire / release on every word, no
// fences), so the copy is race-free in the C++ memory model and under ThreadSanitizer.
// Private to the simulator backend (hal may not depend on rt/, which has its own slot).
//
// Contract: write() from ONE thread at a time (the owner says which); try_read() from any
// thread. Neither allocates, locks, blocks or throws, so both are legal on the control thread.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace cmn::hal::sim {

template <class T>
class SeqlockSlot {
  static_assert(std::is_trivially_copyable_v<T>, "the slot copies T as raw words");

 public:
  // A reader gives up after this many torn reads in a row (the writer was preempted mid-write)
  // rather than spin on a writer it may be starving.
  static constexpr int kMaxReadAttempts = 256;

  // Writer thread only.
  void write(const T& value) noexcept {
    const std::uint64_t seq = seq_.load(std::memory_order_relaxed);
    seq_.store(seq + 1, std::memory_order_relaxed);  // odd: a write is in progress
    const auto* bytes = reinterpret_cast<const std::byte*>(&value);
    for (std::size_t i = 0; i < kWords; ++i) {
      std::uint64_t word = 0;
      std::memcpy(&word, bytes + i * 8, chunk(i));
      // release: a reader that sees this word also sees the odd sequence number before it.
      words_[i].store(word, std::memory_order_release);
    }
    seq_.store(seq + 2, std::memory_order_release);
  }

  // Any thread. True and `out` = the latest complete value; false before the first write or
  // after kMaxReadAttempts torn reads (counted in torn_reads()), and `out` is then unspecified.
  bool try_read(T& out) const noexcept {
    auto* bytes = reinterpret_cast<std::byte*>(&out);
    for (int attempt = 0; attempt < kMaxReadAttempts; ++attempt) {
      const std::uint64_t before = seq_.load(std::memory_order_acquire);
      if (before == 0) return false;
      if ((before & 1U) != 0) continue;
      for (std::size_t i = 0; i < kWords; ++i) {
        // acquire: the sequence re-check below cannot move above these loads.
        const std::uint64_t word = words_[i].load(std::memory_order_acquire);
        std::memcpy(bytes + i * 8, &word, chunk(i));
      }
      if (seq_.load(std::memory_order_relaxed) == before) return true;
    }
    torn_reads_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  bool has_value() const noexcept { return seq_.load(std::memory_order_acquire) != 0; }
  std::uint64_t writes() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }
  std::uint64_t torn_reads() const noexcept { return torn_reads_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;
  static constexpr std::size_t chunk(std::size_t i) {
    return i + 1 < kWords ? 8 : sizeof(T) - 8 * (kWords - 1);
  }

  std::atomic<std::uint64_t> seq_{0};  // even: stable; odd: a write in progress; 0: never written
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
  mutable std::atomic<std::uint64_t> torn_reads_{0};
};

}  // namespace cmn::hal::sim
