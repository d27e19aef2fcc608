#pragma once
// The coarse map: a small grid of free / occupied (optionally unknown) cells, the only map CMN
// localizes and plans on. Conventions (docs/DESIGN.md §5): row-major, (row, col), row 0 at the top;
// headings E = +col, N = -row, W = -col, S = +row.
//
// Pure value type: no I/O, no OpenCV. Map I/O lives in estimators/map_io/.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace cmn {

enum class Cell : std::uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

// What a consumer does with unknown cells. CMN itself only distinguishes free from not-free, so
// every consumer that cannot handle unknown applies one of these explicitly.
enum class UnknownPolicy : std::uint8_t { kKeep, kAsOccupied, kAsFree };

// The four cardinal headings in counter-clockwise order starting east, so that
// heading index == round(yaw_rad / (pi/2)) mod 4 with yaw 0 = east.
enum class Heading : std::uint8_t { kEast = 0, kNorth = 1, kWest = 2, kSouth = 3 };

struct CellIndex {
  int row = 0;
  int col = 0;
  friend bool operator==(const CellIndex&, const CellIndex&) = default;
};

// Cells apart when diagonal steps count as one (the "within one cell" of arrival and success).
inline int chebyshev(CellIndex a, CellIndex b) {
  const int dr = a.row > b.row ? a.row - b.row : b.row - a.row;
  const int dc = a.col > b.col ? a.col - b.col : b.col - a.col;
  return dr > dc ? dr : dc;
}

// One step along a heading in (row, col): E = +col, N = -row, W = -col, S = +row.
CellIndex step(CellIndex from, Heading h);
Heading turned_left(Heading h);   // counter-clockwise by 90 degrees
Heading turned_right(Heading h);  // clockwise by 90 degrees
const char* heading_name(Heading h);

// Free-text provenance carried with a map (written into .cmap metadata).
struct MapMetadata {
  std::optional<double> nominal_cell_size_m;  // a hint only: CMN never trusts the map's scale
  std::string source;                         // where the map came from (file name, tool)
  std::string processing;                     // the parameters used to make it, "key=value ..."
  friend bool operator==(const MapMetadata&, const MapMetadata&) = default;
};

class CoarseMap {
 public:
  static constexpr int kMaxSideCells = 4000;

  CoarseMap() = default;
  // All cells start as `fill`. Throws std::invalid_argument for a side < 1 or > kMaxSideCells.
  CoarseMap(int rows, int cols, Cell fill = Cell::kFree);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  bool empty() const { return cells_.empty(); }
  bool in_bounds(CellIndex c) const {
    return c.row >= 0 && c.row < rows_ && c.col >= 0 && c.col < cols_;
  }

  // Unchecked accessors: the caller guarantees in_bounds().
  Cell at(CellIndex c) const { return cells_[index(c)]; }
  void set(CellIndex c, Cell v) { cells_[index(c)] = v; }
  // Out-of-bounds reads as occupied: the world ends at the map edge.
  bool is_free(CellIndex c) const { return in_bounds(c) && at(c) == Cell::kFree; }

  bool has_unknown() const;
  std::size_t count(Cell v) const;
  double free_fraction() const;

  // The in-bounds 4-neighbours of c, in heading order E, N, W, S; returns how many were written.
  int neighbours4(CellIndex c, std::array<CellIndex, 4>& out) const;

  // A copy with unknown cells replaced per policy (kKeep returns an identical copy).
  CoarseMap with_unknown_as(UnknownPolicy policy) const;

  const std::vector<Cell>& cells() const { return cells_; }
  std::size_t index(CellIndex c) const {
    return static_cast<std::size_t>(c.row) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(c.col);
  }

  MapMetadata& metadata() { return metadata_; }
  const MapMetadata& metadata() const { return metadata_; }

  friend bool operator==(const CoarseMap&, const CoarseMap&) = default;

 private:
  int rows_ = 0;
  int cols_ = 0;
  std::vector<Cell> cells_;
  MapMetadata metadata_;
};

// 4-connected components of free space. label[i] is the component of cell i (row-major), or -1
// for a non-free cell; sizes[k] is the cell count of component k. Components are numbered in
// row-major order of their first cell, so the labelling is deterministic.
struct FreeComponents {
  std::vector<int> label;
  std::vector<std::size_t> sizes;
  std::size_t count() const { return sizes.size(); }
  // Index of the largest component (the first one on ties), or -1 if there is no free cell.
  int largest() const;
};
FreeComponents free_components(const CoarseMap& map);

}  // namespace cmn
