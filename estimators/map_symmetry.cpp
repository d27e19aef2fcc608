#include "estimators/map_symmetry.hpp"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

// One quarter turn counter-clockwise as displayed: (row, col) -> (-col, row) (east becomes north).
CellIndex rotated(CellIndex c, int quarter_turns) {
  for (int q = 0; q < quarter_turns; ++q) c = {-c.col, c.row};
  return c;
}

struct Box {
  int r0 = INT_MAX, c0 = INT_MAX, r1 = INT_MIN, c1 = INT_MIN;  // inclusive
  void add(CellIndex c) {
    r0 = std::min(r0, c.row), r1 = std::max(r1, c.row);
    c0 = std::min(c0, c.col), c1 = std::max(c1, c.col);
  }
};

// Share of `from` cells whose image under (q, t) is free.
double landing_share(const CoarseMap& map, const std::vector<CellIndex>& from, int q, int dr, int dc) {
  int hit = 0;
  for (const CellIndex& c : from) {
    const CellIndex r = rotated(c, q);
    hit += map.is_free({r.row + dr, r.col + dc}) ? 1 : 0;
  }
  return static_cast<double>(hit) / static_cast<double>(from.size());
}

}  // namespace

CellIndex MapTwin::apply(CellIndex c) const {
  const CellIndex r = rotated(c, quarter_turns);
  return {r.row + drow, r.col + dcol};
}

Heading MapTwin::apply(Heading h) const {
  for (int q = 0; q < quarter_turns; ++q) h = turned_left(h);
  return h;
}

std::vector<MapTwin> find_map_twins(const CoarseMap& map, double min_agreement, int slack_cells) {
  if (!(min_agreement > 0.0 && min_agreement <= 1.0))
    throw std::invalid_argument("map twins: min_agreement must be in (0, 1], got " + std::to_string(min_agreement));
  if (slack_cells < 0) throw std::invalid_argument("map twins: slack_cells must be >= 0");
  std::vector<CellIndex> free;
  Box box;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c)
      if (map.is_free({r, c})) {
        free.push_back({r, c});
        box.add({r, c});
      }
  std::vector<MapTwin> out;
  if (free.empty()) return out;
  for (int q = 1; q <= 3; ++q) {
    // The rotated bounding box, moved back onto the original one: the translation to search near.
    Box turned;
    for (const CellIndex corner : {CellIndex{box.r0, box.c0}, CellIndex{box.r1, box.c1}}) turned.add(rotated(corner, q));
    if ((q % 2 == 1) && (box.r1 - box.r0 != box.c1 - box.c0) &&
        std::abs((box.r1 - box.r0) - (box.c1 - box.c0)) > 2 * slack_cells)
      continue;  // a quarter turn cannot map a clearly oblong free space onto itself
    const int base_r = box.r0 - turned.r0, base_c = box.c0 - turned.c0;
    MapTwin best;
    for (int dr = base_r - slack_cells; dr <= base_r + slack_cells; ++dr) {
      for (int dc = base_c - slack_cells; dc <= base_c + slack_cells; ++dc) {
        const double forward = landing_share(map, free, q, dr, dc);
        if (forward < min_agreement || forward <= best.agreement) continue;
        // The inverse image too: the free space must also be covered, not just land inside it.
        std::vector<std::uint8_t> image(static_cast<std::size_t>(map.rows()) * map.cols(), 0);
        for (const CellIndex& c : free) {
          const CellIndex r = rotated(c, q);
          const CellIndex at{r.row + dr, r.col + dc};
          if (map.in_bounds(at)) image[map.index(at)] = 1;
        }
        int covered = 0;
        for (const CellIndex& c : free) covered += image[map.index(c)];
        const double agreement = std::min(forward, static_cast<double>(covered) / static_cast<double>(free.size()));
        if (agreement >= min_agreement && agreement > best.agreement) best = {q, dr, dc, agreement};
      }
    }
    if (best.agreement > 0.0) out.push_back(best);
  }
  std::sort(out.begin(), out.end(), [](const MapTwin& a, const MapTwin& b) { return a.agreement > b.agreement; });
  return out;
}

}  // namespace cmn
