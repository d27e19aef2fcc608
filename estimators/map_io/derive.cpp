#include "estimators/map_io/derive.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cmn {

namespace {

// A cell-to-pixel ratio this close to an integer is taken as that integer, so that the usual
// "0.4 m cells on a 0.05 m map" gives whole-pixel cells instead of slivers from rounding.
constexpr double kIntegerRatioTolerance = 1e-9;
// Means are sums of products of weights; this absorbs their rounding at the threshold.
constexpr double kFractionTolerance = 1e-9;

// Pixel value for averaging: unknown is outside the mapped building, so it blocks like a wall.
double occupancy_value(Cell c) { return c == Cell::kFree ? 0.0 : 1.0; }

void check_inputs(const WorldMap& world, const DeriveParams& params) {
  if (!(std::isfinite(params.cell_size_m) && params.cell_size_m > 0.0)) {
    throw std::invalid_argument("derive: cell_size_m must be a finite number > 0, got " +
                                std::to_string(params.cell_size_m));
  }
  if (!(std::isfinite(params.occupied_fraction) && params.occupied_fraction > 0.0 &&
        params.occupied_fraction <= 1.0)) {
    throw std::invalid_argument("derive: occupied_fraction must be in (0, 1], got " +
                                std::to_string(params.occupied_fraction));
  }
  if (world.width < 1 || world.height < 1 ||
      world.cells.size() !=
          static_cast<std::size_t>(world.width) * static_cast<std::size_t>(world.height)) {
    throw std::invalid_argument("derive: the world map is empty or its cells do not match its size");
  }
  if (!(std::isfinite(world.meta.resolution_m) && world.meta.resolution_m > 0.0) ||
      !world.meta.origin.allFinite()) {
    throw std::invalid_argument("derive: the world map's resolution or origin is invalid");
  }
}

double pixels_per_cell(const WorldMap& world, const DeriveParams& params) {
  const double k = params.cell_size_m / world.meta.resolution_m;
  const double nearest = std::round(k);
  if (nearest >= 1.0 && std::abs(k - nearest) <= kIntegerRatioTolerance * k) return nearest;
  return k;
}

// Cell i of an axis covers pixel coordinates [i*k, (i+1)*k). These helpers use exactly that
// product, so the cells found here and the weights below agree on every boundary.

// The number of cells needed to cover `pixels`: the smallest n with n*k >= pixels.
std::int64_t cells_covering(int pixels, double k) {
  const double estimate = std::ceil(pixels / k);
  if (!(estimate < 1e15)) {
    throw std::invalid_argument("derive: cell_size_m is too small for this world map (over " +
                                std::to_string(CoarseMap::kMaxSideCells) + " cells a side)");
  }
  auto n = static_cast<std::int64_t>(estimate);
  while (n > 1 && static_cast<double>(n - 1) * k >= pixels) --n;
  while (static_cast<double>(n) * k < pixels) ++n;
  return n;
}

// The cell holding pixel coordinate x >= 0 (cell i with i*k <= x < (i+1)*k).
std::int64_t cell_at(double x, double k) {
  auto i = static_cast<std::int64_t>(std::floor(x / k));
  while (i > 0 && static_cast<double>(i) * k > x) --i;
  while (static_cast<double>(i + 1) * k <= x) ++i;
  return i;
}

// A half-open range of coarse cells along one axis.
struct CellRange {
  std::int64_t begin = 0;
  std::int64_t end = 0;
  std::int64_t size() const { return end - begin; }
};

// The inclusive range of pixels along one axis that hold a known (not unknown) cell, or
// {1, 0} when there is none.
struct PixelSpan {
  int first = 1;
  int last = 0;
  bool empty() const { return first > last; }
};

std::array<PixelSpan, 2> known_spans(const WorldMap& world) {
  PixelSpan cols{world.width, -1};
  PixelSpan rows{world.height, -1};
  for (int r = 0; r < world.height; ++r) {
    for (int c = 0; c < world.width; ++c) {
      if (world.at(r, c) == Cell::kUnknown) continue;
      cols.first = std::min(cols.first, c);
      cols.last = std::max(cols.last, c);
      rows.first = std::min(rows.first, r);
      rows.last = std::max(rows.last, r);
    }
  }
  return {cols, rows};
}

// Cells overlapping the known pixels, plus one cell of margin each side, within [0, total).
// Only whole cells with no known pixel in them are dropped.
CellRange cropped_range(const PixelSpan& known, double k, std::int64_t total) {
  const std::int64_t first = cell_at(known.first, k);
  // The last cell that starts before the known span's right edge.
  std::int64_t last = cell_at(known.last + 1.0, k);
  if (static_cast<double>(last) * k >= known.last + 1.0) --last;
  return {std::max<std::int64_t>(first - 1, 0), std::min(last + 2, total)};
}

// How one coarse cell along an axis overlaps the image's pixels.
struct AxisCoverage {
  int first_pixel = 0;
  std::vector<double> weights;  // overlap with pixels first_pixel.., as a fraction of the cell
  double inside = 0.0;          // the part of the cell that lies in the image
};

std::vector<AxisCoverage> axis_coverage(const CellRange& cells, double k, int pixels) {
  std::vector<AxisCoverage> out(static_cast<std::size_t>(cells.size()));
  for (std::int64_t i = cells.begin; i < cells.end; ++i) {
    const double lo = static_cast<double>(i) * k;
    const double hi = static_cast<double>(i + 1) * k;
    AxisCoverage& cover = out[static_cast<std::size_t>(i - cells.begin)];
    cover.first_pixel = static_cast<int>(std::min(std::floor(lo), static_cast<double>(pixels)));
    const int end_pixel = static_cast<int>(std::min(std::ceil(hi), static_cast<double>(pixels)));
    for (int p = cover.first_pixel; p < end_pixel; ++p) {
      const double overlap = std::min(hi, p + 1.0) - std::max(lo, static_cast<double>(p));
      cover.weights.push_back(std::max(overlap, 0.0) / k);
      cover.inside += cover.weights.back();
    }
  }
  return out;
}

// Mean occupancy of every cell, row-major over rows x cols: separable, first along image rows
// (each image row reduced to the coarse columns), then down the columns. The part of a cell
// beyond the image counts as unknown, i.e. occupied.
std::vector<double> mean_occupancy(const WorldMap& world, const std::vector<AxisCoverage>& rows,
                                   const std::vector<AxisCoverage>& cols) {
  const std::size_t n_cols = cols.size();
  std::vector<double> by_row(static_cast<std::size_t>(world.height) * n_cols, 0.0);
  for (int y = 0; y < world.height; ++y) {
    for (std::size_t c = 0; c < n_cols; ++c) {
      double sum = 0.0;
      for (std::size_t j = 0; j < cols[c].weights.size(); ++j) {
        sum += cols[c].weights[j] * occupancy_value(world.at(y, cols[c].first_pixel + static_cast<int>(j)));
      }
      by_row[static_cast<std::size_t>(y) * n_cols + c] = sum;
    }
  }
  std::vector<double> mean(rows.size() * n_cols, 0.0);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < n_cols; ++c) {
      double sum = 0.0;
      for (std::size_t i = 0; i < rows[r].weights.size(); ++i) {
        const auto y = static_cast<std::size_t>(rows[r].first_pixel) + i;
        sum += rows[r].weights[i] * by_row[y * n_cols + c];
      }
      mean[r * n_cols + c] = sum + (1.0 - rows[r].inside * cols[c].inside);
    }
  }
  return mean;
}


std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

MapMetadata derived_metadata(const WorldMap& world, const DeriveParams& params) {
  MapMetadata meta;
  meta.nominal_cell_size_m = params.cell_size_m;
  meta.source = !params.world_name.empty() ? params.world_name : world.meta.image.filename().string();
  meta.processing = "derive cell_size_m=" + shortest(params.cell_size_m) +
                    " occupied_fraction=" + shortest(params.occupied_fraction) +
                    " crop_to_known=" + (params.crop_to_known ? "1" : "0");
  return meta;
}

void check_result_size(const CellRange& rows, const CellRange& cols) {
  if (rows.size() > CoarseMap::kMaxSideCells || cols.size() > CoarseMap::kMaxSideCells) {
    throw std::invalid_argument("derive: the coarse map would be " + std::to_string(rows.size()) +
                                " x " + std::to_string(cols.size()) + " cells, over " +
                                std::to_string(CoarseMap::kMaxSideCells) +
                                " a side; use a larger cell_size_m");
  }
}

}  // namespace

DerivedMap derive_coarse_map(const WorldMap& world, const DeriveParams& params) {
  check_inputs(world, params);
  const double k = pixels_per_cell(world, params);
  CellRange rows{0, cells_covering(world.height, k)};
  CellRange cols{0, cells_covering(world.width, k)};
  if (params.crop_to_known) {
    const auto [known_cols, known_rows] = known_spans(world);
    if (known_cols.empty()) throw std::invalid_argument("derive: the world map has no known cell");
    rows = cropped_range(known_rows, k, rows.end);
    cols = cropped_range(known_cols, k, cols.end);
  }
  check_result_size(rows, cols);

  const std::vector<double> mean =
      mean_occupancy(world, axis_coverage(rows, k, world.height), axis_coverage(cols, k, world.width));
  DerivedMap out{CoarseMap(static_cast<int>(rows.size()), static_cast<int>(cols.size())), {}};
  for (int r = 0; r < out.map.rows(); ++r) {
    for (int c = 0; c < out.map.cols(); ++c) {
      const bool occupied = mean[out.map.index({r, c})] >= params.occupied_fraction - kFractionTolerance;
      out.map.set({r, c}, occupied ? Cell::kOccupied : Cell::kFree);
    }
  }
  if (out.map.count(Cell::kFree) == 0) {
    throw std::invalid_argument("derive: no free cell at cell_size_m=" + shortest(params.cell_size_m) +
                                " and occupied_fraction=" + shortest(params.occupied_fraction));
  }
  out.map.metadata() = derived_metadata(world, params);

  out.affine = world_to_pixel(world) / k;
  out.affine(0, 2) -= static_cast<double>(cols.begin);
  out.affine(1, 2) -= static_cast<double>(rows.begin);
  return out;
}

}  // namespace cmn
