#pragma once
// A bounded, lock-free, single-producer single-consumer queue with its storage inline: the
// hand-off for commands (worker -> control loop) and events (control loop -> worker), where every
// item matters and must arrive once, in order.
//
// Threads: try_push / try_emplace from ONE producer thread, try_pop from ONE consumer thread
// (either may be the control thread); rejected(), size_approx(), capacity() from any thread. Any
// other use is a data race. Nothing blocks, locks or allocates after construction; both sides are
// wait-free. A push on a full queue fails and is counted in rejected(): the producer decides what
// a dropped item means, the supervisor can see that it happened.
//
// Why our own and not boost::lockfree::spsc_queue: (1) the rejection count belongs to the queue
// (crazyflie's rtRej), so no caller can forget it; (2) each side keeps a cached copy of the other
// side's index, as rigtorp's SPSCQueue does, so a push or pop touches the other side's cache line
// only when the cache says full / empty, where boost reads it on every call; (3) storage is
// inline with a compile-time capacity, so the queue lives inside its owner (configured once,
// locked by mlockall) and never touches the heap, not even at construction. The cost is ~100
// lines we test ourselves (tests/rt/spsc_queue_test.cpp, under ThreadSanitizer too).
//
// Layout: the capacity is a power of two and the indices are free-running 64-bit counters
// (full when write - read == Capacity), so no slot is wasted and wrap-around is a mask. The
// producer's and the consumer's members each sit on their own cache line. Because storage is
// inline, sizeof(SpscQueue) is about Capacity * sizeof(T): keep big queues off the stack.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace cmn::rt {

template <class T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 1 && (Capacity & (Capacity - 1)) == 0,
                "Capacity must be a power of two");
  static_assert(std::is_nothrow_destructible_v<T>);
  static_assert(std::is_nothrow_move_constructible_v<T>,
                "try_pop moves out; a throwing move would lose the item");

 public:
  SpscQueue() = default;
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  ~SpscQueue() {
    // Owner thread, once producer and consumer are gone: destroy what was never popped.
    const std::uint64_t write = producer_.write.load(std::memory_order_relaxed);
    for (std::uint64_t i = consumer_.read.load(std::memory_order_relaxed); i != write; ++i) {
      std::destroy_at(slot(i));
    }
  }

  // Producer thread. False (and rejected() + 1) when full; the argument is then unchanged.
  template <class... Args>
  [[nodiscard]] bool try_emplace(Args&&... args) noexcept(
      std::is_nothrow_constructible_v<T, Args&&...>) {
    const std::uint64_t write = producer_.write.load(std::memory_order_relaxed);
    if (write - producer_.read_cache == Capacity) {
      producer_.read_cache = consumer_.read.load(std::memory_order_acquire);
      if (write - producer_.read_cache == Capacity) {
        producer_.rejected.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
    }
    std::construct_at(static_cast<T*>(raw_slot(write)), std::forward<Args>(args)...);
    producer_.write.store(write + 1, std::memory_order_release);
    return true;
  }
  [[nodiscard]] bool try_push(const T& value) noexcept(std::is_nothrow_copy_constructible_v<T>) {
    return try_emplace(value);
  }
  [[nodiscard]] bool try_push(T&& value) noexcept { return try_emplace(std::move(value)); }

  // Consumer thread. Moves the oldest item into `out`; false when empty (`out` unchanged).
  [[nodiscard]] bool try_pop(T& out) noexcept(std::is_nothrow_move_assignable_v<T>) {
    const std::uint64_t read = consumer_.read.load(std::memory_order_relaxed);
    if (read == consumer_.write_cache) {
      consumer_.write_cache = producer_.write.load(std::memory_order_acquire);
      if (read == consumer_.write_cache) return false;
    }
    T* item = slot(read);
    out = std::move(*item);
    std::destroy_at(item);
    consumer_.read.store(read + 1, std::memory_order_release);
    return true;
  }

  // Any thread: pushes refused because the queue was full, since construction.
  std::uint64_t rejected() const noexcept {
    return producer_.rejected.load(std::memory_order_relaxed);
  }
  // Any thread: a snapshot that may be stale by the time it returns (for stats, not for logic).
  std::size_t size_approx() const noexcept {
    const std::uint64_t read = consumer_.read.load(std::memory_order_acquire);
    const std::uint64_t write = producer_.write.load(std::memory_order_acquire);
    return write > read ? static_cast<std::size_t>(write - read) : 0;
  }
  static constexpr std::size_t capacity() noexcept { return Capacity; }

 private:
  static constexpr std::size_t kCacheLine = 64;

  void* raw_slot(std::uint64_t index) noexcept {
    return storage_ + (index & (Capacity - 1)) * sizeof(T);
  }
  // Only for a slot that holds a live T (between construct_at and destroy_at).
  T* slot(std::uint64_t index) noexcept { return std::launder(static_cast<T*>(raw_slot(index))); }

  struct alignas(kCacheLine) Producer {
    std::atomic<std::uint64_t> write{0};  // written by the producer, read by the consumer
    std::uint64_t read_cache = 0;         // producer only: last consumer index it saw
    std::atomic<std::uint64_t> rejected{0};
  };
  struct alignas(kCacheLine) Consumer {
    std::atomic<std::uint64_t> read{0};  // written by the consumer, read by the producer
    std::uint64_t write_cache = 0;       // consumer only: last producer index it saw
  };

  Producer producer_;
  Consumer consumer_;
  // Own cache lines, so an item never shares one with the indices.
  static constexpr std::size_t kStorageAlign = kCacheLine > alignof(T) ? kCacheLine : alignof(T);
  alignas(kStorageAlign) std::byte storage_[Capacity * sizeof(T)];
};

}  // namespace cmn::rt
