#pragma once
// A seam for data-parallel loops in the pure cores: an estimator that has independent work per
// element (the particle filter's measurement) hands it to a ParallelFor it was given, and
// estimators/ itself starts no thread (docs/DESIGN.md §2). The daemon's WorkerPool
// (daemon/runtime/worker_pool.hpp) implements it; without one the estimator runs the loop itself.
//
// The body is a plain function pointer and a context, so a run allocates nothing.

#include <cstddef>

namespace cmn {

class ParallelFor {
 public:
  using Body = void (*)(void* context, std::size_t begin, std::size_t end);

  virtual ~ParallelFor() = default;
  // Threads a run uses, the caller's included (>= 1).
  virtual int threads() const = 0;
  // Calls body(context, begin, end) on disjoint contiguous ranges that cover [0, n) exactly, at
  // most threads() of them at once, one of them on the calling thread; returns when all have
  // returned. The body must not throw. One caller at a time.
  virtual void run(std::size_t n, Body body, void* context) = 0;
};

}  // namespace cmn
