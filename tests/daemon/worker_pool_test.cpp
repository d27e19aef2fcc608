#include "daemon/runtime/worker_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "estimators/particle_filter.hpp"
#include "tests/support/coarse_raycast.hpp"
#include "tests/support/test_room.hpp"

namespace cmn {
namespace {

struct Marks {
  std::vector<std::atomic<int>> hits;
  std::atomic<int> calls{0};
  std::vector<std::thread::id> ids;
  explicit Marks(std::size_t n) : hits(n) {}
};

void mark(void* c, std::size_t begin, std::size_t end) {
  auto* m = static_cast<Marks*>(c);
  m->calls.fetch_add(1);
  for (std::size_t i = begin; i < end; ++i) m->hits[i].fetch_add(1);
}

TEST(WorkerPool, EveryIndexRunsExactlyOnceWhateverTheCountAndThreads) {
  for (int threads : {1, 2, 3, 8}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (std::size_t n : {0u, 1u, 2u, 5u, 7u, 1000u, 100003u}) {
      Marks m(n);
      pool.run(n, &mark, &m);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(m.hits[i].load(), 1) << "threads " << threads << " n " << n << " i " << i;
      EXPECT_LE(m.calls.load(), threads);
    }
  }
}

TEST(WorkerPool, ManyRunsInARowEachWaitForAllShares) {
  WorkerPool pool(3);
  std::vector<int> out(3000, 0);
  for (int round = 1; round <= 500; ++round) {
    struct Job {
      std::vector<int>* out;
      int round;
    } job{&out, round};
    pool.run(out.size(), [](void* c, std::size_t b, std::size_t e) {
      auto* j = static_cast<Job*>(c);
      for (std::size_t i = b; i < e; ++i) (*j->out)[i] = j->round;
    }, &job);
    // run() returned: every share of this round is written (none is still running).
    for (std::size_t i = 0; i < out.size(); ++i) ASSERT_EQ(out[i], round) << "round " << round << " i " << i;
  }
}

TEST(WorkerPool, SharesRunOnSeveralThreads) {
  WorkerPool pool(2);
  std::atomic<int> on_caller{0}, elsewhere{0};
  struct Job {
    std::thread::id caller;
    std::atomic<int>* on_caller;
    std::atomic<int>* elsewhere;
  } job{std::this_thread::get_id(), &on_caller, &elsewhere};
  pool.run(100, [](void* c, std::size_t, std::size_t) {
    auto* j = static_cast<Job*>(c);
    (std::this_thread::get_id() == j->caller ? *j->on_caller : *j->elsewhere).fetch_add(1);
  }, &job);
  EXPECT_EQ(on_caller.load(), 1);
  EXPECT_EQ(elsewhere.load(), 1);
}

TEST(WorkerPool, RefusesACountOutOfRange) {
  EXPECT_THROW(WorkerPool(0), std::invalid_argument);
  EXPECT_THROW(WorkerPool(65), std::invalid_argument);
}

// The particle filter weighs each particle on its own: with the measurement spread over a pool
// the particles and weights are bit for bit those of the single-threaded filter.
TEST(WorkerPool, TheParticleFilterGivesTheSameResultsOnAPool) {
  const CoarseMap map = testing::l_room();
  for (const ParticleMeasurement kind : {ParticleMeasurement::kLikelihoodField, ParticleMeasurement::kPatchMse}) {
    ParticleFilterParams p;
    p.initial_particles = p.max_particles = 20000;
    p.min_particles = 500;
    p.measurement = kind;
    ParticleFilter alone(map, p, 9), pooled(map, p, 9);
    WorkerPool pool(3);
    pooled.set_parallel(&pool);
    std::mt19937 rng(4);
    double x = 4.5, y = 1.5;
    for (int k = 0; k < 8; ++k) {
      const Scan scan = testing::raycast_scan(map, x, y, 0.0, 0.4, 180, 12.0, 0.02, &rng);
      const Pose2 move(0.1, 0.0, 0.0);
      for (ParticleFilter* f : {&alone, &pooled}) {
        f->predict(move);
        f->measure(scan);
        f->resample();
      }
      x += 0.25;
      ASSERT_EQ(alone.size(), pooled.size());
      for (std::size_t i = 0; i < alone.size(); ++i) {
        ASSERT_EQ(alone.x_cells()[i], pooled.x_cells()[i]) << i;
        ASSERT_EQ(alone.yaw_rad()[i], pooled.yaw_rad()[i]) << i;
        ASSERT_EQ(alone.weights()[i], pooled.weights()[i]) << i;
      }
    }
  }
}

}  // namespace
}  // namespace cmn
