#include "daemon/config/did_you_mean.hpp"

#include <algorithm>
#include <numeric>
#include <vector>

namespace cmn {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // One row of the Wagner-Fischer table at a time.
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), std::size_t{0});
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::optional<std::string> closest_name(std::string_view name, std::span<const std::string> candidates) {
  for (const std::string& c : candidates)
    if (c.size() > name.size() + 1 && c.starts_with(name) && c[name.size()] == '_') return c;
  const std::size_t near_enough = std::max<std::size_t>(3, name.size() / 4);
  std::optional<std::string> best;
  std::size_t best_distance = near_enough + 1;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(name, c);
    if (d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

}  // namespace cmn
