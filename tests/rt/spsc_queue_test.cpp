#include "rt/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

namespace cmn::rt {
namespace {

// Counts the live objects of Tracked; shared by the threads of one test.
struct Census {
  std::atomic<std::int64_t> constructed{0};
  std::atomic<std::int64_t> destroyed{0};
  std::int64_t alive() const { return constructed.load() - destroyed.load(); }
};

// An element that knows whether it is alive: every construction and destruction is counted, and
// a destroyed (or never constructed) object has a wrong magic, so using one is caught.
class Tracked {
 public:
  static constexpr std::uint64_t kAlive = 0xA11CE5EEDull;

  Tracked() = default;  // an empty target for try_pop; not counted
  Tracked(Census* census, std::uint64_t value) : census_(census), value_(value) { count_birth(); }
  Tracked(const Tracked& o) : census_(o.census_), value_(o.value_) {
    check_alive(o);
    count_birth();
  }
  Tracked(Tracked&& o) noexcept : census_(o.census_), value_(o.value_) {
    check_alive(o);
    count_birth();
  }
  Tracked& operator=(Tracked&& o) noexcept {
    check_alive(o);
    if (census_ != nullptr) census_->destroyed.fetch_add(1);
    census_ = o.census_;
    value_ = o.value_;
    count_birth();
    return *this;
  }
  Tracked& operator=(const Tracked&) = delete;
  ~Tracked() {
    if (census_ != nullptr) census_->destroyed.fetch_add(1);
    magic_ = 0;
  }

  std::uint64_t value() const { return value_; }
  bool alive() const { return magic_ == kAlive; }

 private:
  static void check_alive(const Tracked& o) {
    EXPECT_EQ(o.magic_, kAlive) << "use of a dead object";
  }
  void count_birth() {
    magic_ = kAlive;
    if (census_ != nullptr) census_->constructed.fetch_add(1);
  }

  Census* census_ = nullptr;
  std::uint64_t value_ = 0;
  std::uint64_t magic_ = kAlive;
};

TEST(RtSpscQueue, FullQueueRejectsAndCountsThenDrainsInOrder) {
  Census census;
  {
    SpscQueue<Tracked, 4> q;
    EXPECT_EQ(q.capacity(), 4u);
    for (std::uint64_t i = 0; i < 4; ++i) ASSERT_TRUE(q.try_push(Tracked(&census, i)));
    EXPECT_EQ(q.size_approx(), 4u);
    EXPECT_FALSE(q.try_push(Tracked(&census, 99)));
    EXPECT_FALSE(q.try_emplace(&census, 100));
    EXPECT_EQ(q.rejected(), 2u);
    Tracked out;
    for (std::uint64_t i = 0; i < 4; ++i) {
      ASSERT_TRUE(q.try_pop(out));
      EXPECT_EQ(out.value(), i);
    }
    EXPECT_FALSE(q.try_pop(out));
    EXPECT_EQ(out.value(), 3u);  // unchanged by the failed pop
    EXPECT_EQ(q.size_approx(), 0u);
    // Space again after draining, across the wrap of the ring.
    for (std::uint64_t i = 10; i < 13; ++i) ASSERT_TRUE(q.try_push(Tracked(&census, i)));
    ASSERT_TRUE(q.try_pop(out));
    EXPECT_EQ(out.value(), 10u);
  }
  EXPECT_EQ(census.alive(), 0) << "constructed " << census.constructed << ", destroyed "
                               << census.destroyed;
}

TEST(RtSpscQueue, DestructorDestroysWhatWasNeverPopped) {
  Census census;
  {
    SpscQueue<Tracked, 8> q;
    for (std::uint64_t i = 0; i < 5; ++i) ASSERT_TRUE(q.try_emplace(&census, i));
    EXPECT_EQ(census.alive(), 5);
  }
  EXPECT_EQ(census.alive(), 0);
}

TEST(RtSpscQueue, CarriesMoveOnlyValues) {
  SpscQueue<std::unique_ptr<int>, 2> q;
  ASSERT_TRUE(q.try_push(std::make_unique<int>(7)));
  std::unique_ptr<int> out;
  ASSERT_TRUE(q.try_pop(out));
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(*out, 7);
}

// One producer, one consumer, a small ring so it is full and empty often: every value arrives
// exactly once and in order, every refused push is counted, nothing leaks. Run under TSan too.
TEST(RtSpscQueue, TwoThreadStressDeliversEverythingOnceInOrder) {
  constexpr std::uint64_t kItems = 100'000;
  Census census;
  std::uint64_t producer_refusals = 0;
  std::uint64_t received = 0;
  std::uint64_t queue_rejected = 0;
  {
    auto q = std::make_unique<SpscQueue<Tracked, 64>>();
    std::atomic<bool> consumer_quit{
        false};  // a failed assertion must not leave the producer spinning
    std::thread producer([&] {
      for (std::uint64_t i = 0; i < kItems; ++i) {
        while (!q->try_emplace(&census, i)) {
          if (consumer_quit.load()) return;
          ++producer_refusals;
        }
      }
    });
    auto consume = [&] {
      Tracked out;
      while (received < kItems) {
        if (!q->try_pop(out)) continue;
        ASSERT_TRUE(out.alive());
        ASSERT_EQ(out.value(), received) << "out of order or duplicated";
        ++received;
      }
    };
    std::thread consumer([&] {
      consume();
      consumer_quit.store(true);
    });
    producer.join();
    consumer.join();
    queue_rejected = q->rejected();
    Tracked extra;
    EXPECT_FALSE(q->try_pop(extra)) << "more values than were pushed";
  }
  EXPECT_EQ(received, kItems);
  EXPECT_EQ(queue_rejected, producer_refusals);
  EXPECT_EQ(census.alive(), 0);
  EXPECT_GE(census.constructed.load(), static_cast<std::int64_t>(kItems));
}

}  // namespace
}  // namespace cmn::rt
