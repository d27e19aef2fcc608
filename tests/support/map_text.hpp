#pragma once
// Coarse maps written as text in tests: '#' occupied, '?' unknown, anything else free; one
// string per row, row 0 first.

#include <string>
#include <vector>

#include "estimators/coarse_map.hpp"

namespace cmn::testing {

inline CoarseMap from_rows(const std::vector<std::string>& rows) {
  CoarseMap m(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()));
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const char ch = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
      m.set({r, c}, ch == '#' ? Cell::kOccupied : ch == '?' ? Cell::kUnknown : Cell::kFree);
    }
  return m;
}

}  // namespace cmn::testing
