#include "estimators/coarse_map.hpp"

#include <algorithm>
#include <stdexcept>

namespace cmn {

CellIndex step(CellIndex from, Heading h) {
  switch (h) {
    case Heading::kEast: return {from.row, from.col + 1};
    case Heading::kNorth: return {from.row - 1, from.col};
    case Heading::kWest: return {from.row, from.col - 1};
    case Heading::kSouth: return {from.row + 1, from.col};
  }
  return from;
}

Heading turned_left(Heading h) {
  return static_cast<Heading>((static_cast<int>(h) + 1) % 4);
}

Heading turned_right(Heading h) {
  return static_cast<Heading>((static_cast<int>(h) + 3) % 4);
}

const char* heading_name(Heading h) {
  switch (h) {
    case Heading::kEast: return "E";
    case Heading::kNorth: return "N";
    case Heading::kWest: return "W";
    case Heading::kSouth: return "S";
  }
  return "?";
}

CoarseMap::CoarseMap(int rows, int cols, Cell fill) : rows_(rows), cols_(cols) {
  if (rows < 1 || cols < 1 || rows > kMaxSideCells || cols > kMaxSideCells) {
    throw std::invalid_argument("coarse map size " + std::to_string(rows) + "x" +
                                std::to_string(cols) + " is outside 1.." +
                                std::to_string(kMaxSideCells) + " cells a side");
  }
  cells_.assign(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), fill);
}

bool CoarseMap::has_unknown() const {
  return std::find(cells_.begin(), cells_.end(), Cell::kUnknown) != cells_.end();
}

std::size_t CoarseMap::count(Cell v) const {
  return static_cast<std::size_t>(std::count(cells_.begin(), cells_.end(), v));
}

double CoarseMap::free_fraction() const {
  if (cells_.empty()) return 0.0;
  return static_cast<double>(count(Cell::kFree)) / static_cast<double>(cells_.size());
}

int CoarseMap::neighbours4(CellIndex c, std::array<CellIndex, 4>& out) const {
  int n = 0;
  for (int h = 0; h < 4; ++h) {
    const CellIndex s = step(c, static_cast<Heading>(h));
    if (in_bounds(s)) out[static_cast<std::size_t>(n++)] = s;
  }
  return n;
}

CoarseMap CoarseMap::with_unknown_as(UnknownPolicy policy) const {
  CoarseMap out = *this;
  if (policy == UnknownPolicy::kKeep) return out;
  const Cell replacement = policy == UnknownPolicy::kAsFree ? Cell::kFree : Cell::kOccupied;
  std::replace(out.cells_.begin(), out.cells_.end(), Cell::kUnknown, replacement);
  return out;
}

int FreeComponents::largest() const {
  if (sizes.empty()) return -1;
  return static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
}

FreeComponents free_components(const CoarseMap& map) {
  FreeComponents fc;
  fc.label.assign(map.cells().size(), -1);
  std::vector<CellIndex> stack;
  std::array<CellIndex, 4> nb{};
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      const CellIndex seed{r, c};
      if (map.at(seed) != Cell::kFree || fc.label[map.index(seed)] >= 0) continue;
      const int id = static_cast<int>(fc.sizes.size());
      std::size_t size = 0;
      fc.label[map.index(seed)] = id;
      stack.push_back(seed);
      while (!stack.empty()) {
        const CellIndex cur = stack.back();
        stack.pop_back();
        ++size;
        const int n = map.neighbours4(cur, nb);
        for (int k = 0; k < n; ++k) {
          const CellIndex q = nb[static_cast<std::size_t>(k)];
          if (map.at(q) == Cell::kFree && fc.label[map.index(q)] < 0) {
            fc.label[map.index(q)] = id;
            stack.push_back(q);
          }
        }
      }
      fc.sizes.push_back(size);
    }
  }
  return fc;
}

}  // namespace cmn
