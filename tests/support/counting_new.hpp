#pragma once
// Replaces the global operator new / delete (every form) by counting forwarders to malloc / free,
// so a test or benchmark can assert that a hot path does not allocate. The count is per thread,
// so threads left running by other tests cannot disturb a measurement.
//
// Include in exactly ONE translation unit per executable: replacement allocation functions must
// not be inline, so a second inclusion is a duplicate-symbol link error. ASan still sees every
// allocation through its malloc / free interceptors.

#include <cstddef>
#include <cstdlib>
#include <new>

namespace cmn::testing {

constinit thread_local std::size_t g_allocations_on_this_thread = 0;

// How many times operator new (any form) has run on the calling thread.
inline std::size_t allocations_on_this_thread() { return g_allocations_on_this_thread; }

inline void* counted_malloc(std::size_t size) {
  ++g_allocations_on_this_thread;
  return std::malloc(size == 0 ? 1 : size);
}

inline void* counted_aligned(std::size_t size, std::align_val_t align) {
  ++g_allocations_on_this_thread;
  const auto a = static_cast<std::size_t>(align);
  const std::size_t rounded = (size + a - 1) / a * a;  // aligned_alloc wants a multiple
  return std::aligned_alloc(a, rounded == 0 ? a : rounded);
}

// Out of line so that GCC, inlining a delete into its caller, does not see free() meet a pointer
// from operator new and warn about a mismatch that the replacement makes correct.
[[gnu::noinline]] inline void release(void* p) noexcept { std::free(p); }

inline void* throw_if_null(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

}  // namespace cmn::testing

void* operator new(std::size_t size) {
  return cmn::testing::throw_if_null(cmn::testing::counted_malloc(size));
}
void* operator new[](std::size_t size) {
  return cmn::testing::throw_if_null(cmn::testing::counted_malloc(size));
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return cmn::testing::counted_malloc(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return cmn::testing::counted_malloc(size);
}
void* operator new(std::size_t size, std::align_val_t align) {
  return cmn::testing::throw_if_null(cmn::testing::counted_aligned(size, align));
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return cmn::testing::throw_if_null(cmn::testing::counted_aligned(size, align));
}
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return cmn::testing::counted_aligned(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return cmn::testing::counted_aligned(size, align);
}

void operator delete(void* p) noexcept { cmn::testing::release(p); }
void operator delete[](void* p) noexcept { cmn::testing::release(p); }
void operator delete(void* p, std::size_t) noexcept { cmn::testing::release(p); }
void operator delete[](void* p, std::size_t) noexcept { cmn::testing::release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { cmn::testing::release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { cmn::testing::release(p); }
void operator delete(void* p, std::align_val_t) noexcept { cmn::testing::release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { cmn::testing::release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { cmn::testing::release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  cmn::testing::release(p);
}
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  cmn::testing::release(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  cmn::testing::release(p);
}
