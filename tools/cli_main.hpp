#pragma once
// What every cmn binary does with an error (docs/DESIGN.md §6.1): one line on stderr, prefixed
// with the binary's name; exit 2 for bad input or usage, 1 for anything else.

#include <iostream>
#include <stdexcept>

#include "estimators/map_io/map_io_error.hpp"

namespace cmn::tools {

// Bad usage found after parsing (a missing combination of options, an impossible goal, ...).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class Run>
int guarded_main(const char* name, Run&& run) {
  try {
    return run();
  } catch (const UsageError& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 2;
  } catch (const MapIoError& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace cmn::tools
