// The one inclusion of the counting operator new in cmn_hal_tests (cmn_tests has its own in
// tests/estimators/discrete_bayes_filter_test.cpp); tests/hal/allocations.hpp declares its counter.
#include "tests/support/counting_new.hpp"  // IWYU pragma: keep
