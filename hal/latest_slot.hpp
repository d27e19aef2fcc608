#pragma once
// A latest-value slot: one writer publishes values of a trivially copyable T, any number of
// readers copy the newest one. The one hand-off for "the latest sample" in hal and rt
// (odometry, a ~16 KiB ScanSample, the control loop's stats and report) where only the newest
// value matters and old ones may be dropped. It lives in the HAL's header-only interface
// (cmn_hal_iface) so that the drivers and the simulator use it without depending on rt/;
// rt/latest_slot.hpp re-exports it as cmn::rt::LatestSlot.
//
// Why a seqlock and not a triple buffer: a triple buffer serves exactly one reader, and the latest
// scan is read by both the control loop and the worker; the stats by the status server and the
// supervisor. The seqlock allows many readers and the writer never waits for them.
//
// Threads: write() from ONE thread only (a second writer corrupts the sequence); read(),
// version() and contended_reads() from any thread. None blocks, locks or allocates. write() is
// wait-free. read() retries a torn copy at most kMaxReadAttempts times and then reports
// kContended (the writer kept writing during every attempt) instead of spinning on the control
// thread. read() copies through a scratch copy of T on the reader's stack (sizeof(T) bytes:
// 16 KiB for a scan, inside the control thread's prefaulted stack), so `out` is only ever
// written with a complete value: after any result other than kNew it is exactly as it was.
//
// Memory model: the payload is copied word by word with atomic accesses (std::atomic_ref): the
// writer stores each word with release, so a reader that loads (acquire) any word of a write also
// sees the odd sequence stored before it, and its re-check of the sequence fails; a complete
// write ends with a release store of the even sequence. No standalone fences (GCC rejects
// atomic_thread_fence under -fsanitize=thread), and on x86 these are plain moves. A concurrent
// read is therefore not a data race and ThreadSanitizer checks the real code. (Boehm, "Can
// seqlocks get along with programming language memory models?", 2012, discusses the variants.)

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace cmn::hal {

enum class SlotRead : std::uint8_t {
  kNew,        // `out` holds a value newer than the version the reader passed in
  kUnchanged,  // nothing newer than that version; `out` untouched
  kEmpty,      // nothing was ever written; `out` untouched
  kContended,  // every attempt overlapped a write; `out` untouched, try again later
};

template <class T>
class LatestSlot {
  static_assert(std::is_trivially_copyable_v<T>, "the slot copies T as raw words");

 public:
  static constexpr int kMaxReadAttempts = 8;
  // Version 0 means "never written": a reader starts with last_seen_version = 0.
  static constexpr std::uint64_t kNoVersion = 0;

  LatestSlot() = default;
  LatestSlot(const LatestSlot&) = delete;
  LatestSlot& operator=(const LatestSlot&) = delete;

  // Writer thread only. Versions count writes: the first value is version 1.
  void write(const T& value) noexcept {
    const std::uint64_t seq = sequence_.load(std::memory_order_relaxed);
    sequence_.store(seq + 1, std::memory_order_relaxed);  // odd: write in progress
    const auto* src = reinterpret_cast<const unsigned char*>(&value);
    for (std::size_t i = 0; i < kWords; ++i) {
      Word w = 0;
      std::memcpy(&w, src + i * sizeof(Word), bytes_in_word(i));
      std::atomic_ref<Word>(words_[i]).store(w, std::memory_order_release);
    }
    sequence_.store(seq + 2, std::memory_order_release);  // even: value complete
  }

  // Any thread. Copies the newest value into `out` if its version is newer than
  // last_seen_version, and sets last_seen_version to it. Otherwise `out` and last_seen_version
  // are untouched. A kContended result is counted (contended_reads()).
  SlotRead read(T& out, std::uint64_t& last_seen_version) const noexcept {
    for (int attempt = 0; attempt < kMaxReadAttempts; ++attempt) {
      const std::uint64_t before = sequence_.load(std::memory_order_acquire);
      if (before == 0) return SlotRead::kEmpty;
      if (before % 2 != 0) continue;  // a write is in progress
      if (before / 2 == last_seen_version) return SlotRead::kUnchanged;
      // Into a scratch copy first: a torn attempt must never reach `out`.
      std::array<Word, kWords> scratch;
      for (std::size_t i = 0; i < kWords; ++i) {
        scratch[i] = std::atomic_ref<Word>(words_[i]).load(std::memory_order_acquire);
      }
      if (sequence_.load(std::memory_order_relaxed) == before) {
        std::memcpy(static_cast<void*>(&out), scratch.data(),
                    sizeof(T));  // T is trivially copyable
        last_seen_version = before / 2;
        return SlotRead::kNew;
      }
    }
    contended_reads_.fetch_add(1, std::memory_order_relaxed);
    return SlotRead::kContended;
  }

  // Any thread: the newest complete value into `out`, whatever the reader saw before: kNew,
  // kEmpty or kContended (never kUnchanged). For readers that keep no version.
  SlotRead read_latest(T& out) const noexcept {
    std::uint64_t none = kNoVersion;
    return read(out, none);
  }

  // Any thread: the version of the newest complete value (kNoVersion if none), which is also the
  // number of completed writes. A reader can poll this cheaply before copying a large T.
  std::uint64_t version() const noexcept { return sequence_.load(std::memory_order_acquire) / 2; }

  // Any thread: how many read() calls gave up as kContended (rejections are counted, not hidden).
  std::uint64_t contended_reads() const noexcept {
    return contended_reads_.load(std::memory_order_relaxed);
  }

 private:
  using Word = std::uint64_t;
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(Word) - 1) / sizeof(Word);
  static constexpr std::size_t kCacheLine = 64;

  static constexpr std::size_t bytes_in_word(std::size_t i) noexcept {
    return i + 1 < kWords ? sizeof(Word) : sizeof(T) - i * sizeof(Word);
  }

  alignas(kCacheLine) std::atomic<std::uint64_t> sequence_{0};
  // mutable: read() loads it through std::atomic_ref, which C++20 offers only for non-const.
  alignas(kCacheLine) mutable std::array<Word, kWords> words_{};
  // Written by readers, only on contention: off the sequence's line, so it does not slow the
  // uncontended path.
  alignas(kCacheLine) mutable std::atomic<std::uint64_t> contended_reads_{0};
};

}  // namespace cmn::hal
