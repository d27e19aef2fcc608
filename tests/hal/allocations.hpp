#pragma once
// The allocation counter of tests/support/counting_new.hpp, which only one translation unit of
// cmn_tests may include (it replaces operator new): this declares the counter it defines.

#include <cstddef>

namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}  // namespace cmn::testing
