#pragma once
// The worker's helpers for the particle filter's measurement (navigation.continuous.
// filter_threads): a fixed set of threads that each take one contiguous share of a
// ParallelFor::run and sleep in between. The calling thread (the worker) takes the first share
// and waits for the rest, so a run is a fork-join with no allocation and no queue.
//
// Threads: the helpers are rt::ThreadRole::kFilterHelper rows (SCHED_OTHER, "cmn-filter"); they
// start in the constructor and are joined in the destructor. run() may be called from one
// thread at a time (the worker); threads() from any.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "estimators/parallel_for.hpp"

namespace cmn {

class WorkerPool final : public ParallelFor {
 public:
  // `threads` in 1..64, the caller's included (1: no helper, run() calls the body itself).
  // Throws std::invalid_argument outside that range, std::system_error if a thread cannot start.
  explicit WorkerPool(int threads);
  ~WorkerPool() override;
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const override { return static_cast<int>(helpers_.size()) + 1; }
  void run(std::size_t n, Body body, void* context) override;

 private:
  void helper_main(std::size_t index);
  // Share k of [0, n) among `threads()` threads: [k n / t, (k + 1) n / t).
  std::size_t share_begin(std::size_t k) const;

  std::vector<std::thread> helpers_;
  // Guarded by mutex_: the current job and the count of helpers still on it.
  std::mutex mutex_;
  std::condition_variable start_, done_;
  std::uint64_t generation_ = 0;  // advanced by each run(); a helper runs each generation once
  bool stopping_ = false;
  std::size_t n_ = 0;
  Body body_ = nullptr;
  void* context_ = nullptr;
  std::size_t pending_ = 0;
};

}  // namespace cmn
