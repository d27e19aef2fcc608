#include "daemon/runtime/worker_pool.hpp"

#include <pthread.h>

#include <stdexcept>
#include <string>

#include "rt/thread_table.hpp"

namespace cmn {

WorkerPool::WorkerPool(int threads) {
  if (threads < 1 || threads > 64) {
    throw std::invalid_argument("worker pool: threads must be 1..64, got " + std::to_string(threads));
  }
  helpers_.reserve(static_cast<std::size_t>(threads - 1));
  try {
    for (int k = 1; k < threads; ++k) helpers_.emplace_back([this, k] { helper_main(static_cast<std::size_t>(k)); });
  } catch (...) {
    {
      const std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    start_.notify_all();
    for (std::thread& t : helpers_) t.join();
    throw;
  }
}

WorkerPool::~WorkerPool() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  start_.notify_all();
  for (std::thread& t : helpers_) t.join();
}

std::size_t WorkerPool::share_begin(std::size_t k) const {
  const auto t = static_cast<std::size_t>(threads());
  return k * n_ / t;
}

void WorkerPool::run(std::size_t n, Body body, void* context) {
  if (helpers_.empty() || n < static_cast<std::size_t>(threads())) {
    if (n > 0) body(context, 0, n);
    return;
  }
  {
    const std::lock_guard lock(mutex_);
    n_ = n;
    body_ = body;
    context_ = context;
    pending_ = helpers_.size();
    ++generation_;
  }
  start_.notify_all();
  body(context, 0, share_begin(1));
  std::unique_lock lock(mutex_);
  done_.wait(lock, [this] { return pending_ == 0; });
}

void WorkerPool::helper_main(std::size_t index) {
  const rt::ThreadSpec& spec = rt::thread_spec(rt::ThreadRole::kFilterHelper);
  const std::string name(spec.name);
  pthread_setname_np(pthread_self(), name.c_str());  // best effort: only a name in `top -H`
  std::uint64_t seen = 0;
  for (;;) {
    std::size_t begin = 0, end = 0;
    Body body = nullptr;
    void* context = nullptr;
    {
      std::unique_lock lock(mutex_);
      start_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
      begin = share_begin(index);
      end = share_begin(index + 1);
      body = body_;
      context = context_;
    }
    if (end > begin) body(context, begin, end);
    bool last = false;
    {
      const std::lock_guard lock(mutex_);
      last = --pending_ == 0;
    }
    if (last) done_.notify_one();
  }
}

}  // namespace cmn
