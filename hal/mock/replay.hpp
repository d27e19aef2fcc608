#pragma once
// Replay by stamp: a scripted sample is "there" from its stamp on, so the latest one at time t
// is the last with stamp <= t. The scripts are checked once, at construction.

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "hal/types.hpp"

namespace cmn::hal::mock {

// Where a sample keeps its stamp (BaseState keeps it in odom).
struct StampOf {
  template <class Sample>
  TimeNs operator()(const Sample& s) const noexcept {
    return s.stamp_ns;
  }
  TimeNs operator()(const BaseState& s) const noexcept { return s.odom.stamp_ns; }
};

// Throws std::invalid_argument naming `what` unless the stamps are non-decreasing.
template <class Sample>
void require_sorted_by_stamp(const std::vector<Sample>& script, const std::string& what) {
  const auto earlier = [](const Sample& a, const Sample& b) { return StampOf{}(a) < StampOf{}(b); };
  const bool sorted = std::is_sorted(script.begin(), script.end(), earlier);
  if (!sorted) throw std::invalid_argument(what + ": the script's stamps must not decrease");
}

// The last sample with stamp <= t, or nullptr. Binary search: no allocation, no mutation, so
// several threads may replay one script.
template <class Sample>
const Sample* latest_at(const std::vector<Sample>& script, TimeNs t) noexcept {
  const auto after = std::upper_bound(script.begin(), script.end(), t,
                                      [](TimeNs v, const Sample& s) { return v < StampOf{}(s); });
  return after == script.begin() ? nullptr : &*(after - 1);
}

}  // namespace cmn::hal::mock
