#include "estimators/map_io/sketch.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "estimators/map_io/derive.hpp"

namespace cmn {

namespace {

// One independent random stream per distortion, so that turning one on does not change what the
// others draw. std::seed_seq's algorithm is fixed by the standard, and the draws below use the raw
// 64-bit output (not std::uniform_*_distribution, whose algorithm is the library's choice), so a
// seed gives the same sketch with any standard library.
enum class Stream : std::uint32_t { kGeometry = 1, kWarp = 2, kFurniture = 3, kWalls = 4, kWrongCells = 5 };

std::mt19937_64 stream(std::uint64_t seed, Stream which) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(which)};
  return std::mt19937_64(seq);
}

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
double uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }
std::size_t uniform_index(std::mt19937_64& rng, std::size_t n) {
  return std::min(static_cast<std::size_t>(uniform01(rng) * static_cast<double>(n)), n - 1);
}

constexpr double kMaxStretch = 0.5;
constexpr double kMaxRandomStretch = 0.25;
constexpr double kMaxRotationDeg = 3.0;
constexpr double kMaxWarpCells = 2.0;
constexpr int kWarpWaves = 3;          // plane waves per axis
constexpr double kWarpNodesPerLength = 4.0;
// Above this the fixed-point inversion converges slowly, and at 1 the warp can fold the map.
constexpr double kMaxWarpContraction = 0.8;
constexpr int kMaxInverseIterations = 200;
constexpr double kInverseToleranceM = 1e-10;
constexpr int kMinSamplesPerSide = 4;
constexpr int kMaxSamplesPerSide = 64;
constexpr double kFractionTolerance = 1e-9;  // as derive: rounding of means at the threshold
constexpr double kIntegerRatioTolerance = 1e-9;
constexpr double kEdgeSnapCells = 1e-6;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sketch: " + what);
}

bool in_range(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

void check_params(const WorldMap& world, const SketchParams& p) {
  require(std::isfinite(p.cell_size_m) && p.cell_size_m > 0.0,
          "cell_size_m must be a finite number > 0, got " + shortest(p.cell_size_m));
  require(std::isfinite(p.occupied_fraction) && p.occupied_fraction > 0.0 && p.occupied_fraction <= 1.0,
          "occupied_fraction must be in (0, 1], got " + shortest(p.occupied_fraction));
  require(in_range(p.stretch_x, -kMaxStretch, kMaxStretch),
          "stretch_x must be in [-0.5, 0.5], got " + shortest(p.stretch_x));
  require(in_range(p.stretch_y, -kMaxStretch, kMaxStretch),
          "stretch_y must be in [-0.5, 0.5], got " + shortest(p.stretch_y));
  require(in_range(p.random_stretch, 0.0, kMaxRandomStretch),
          "random_stretch must be in [0, 0.25], got " + shortest(p.random_stretch));
  require(in_range(p.rotation_deg, -kMaxRotationDeg, kMaxRotationDeg),
          "rotation_deg must be in [-3, 3], got " + shortest(p.rotation_deg));
  require(in_range(p.random_rotation_deg, 0.0, kMaxRotationDeg),
          "random_rotation_deg must be in [0, 3], got " + shortest(p.random_rotation_deg));
  require(in_range(p.warp_cells, 0.0, kMaxWarpCells),
          "warp_cells must be in [0, 2], got " + shortest(p.warp_cells));
  require(std::isfinite(p.warp_length_m) && p.warp_length_m > 0.0,
          "warp_length_m must be a finite number > 0, got " + shortest(p.warp_length_m));
  require(in_range(p.drop_furniture, 0.0, 1.0),
          "drop_furniture must be in [0, 1], got " + shortest(p.drop_furniture));
  require(std::isfinite(p.furniture_max_m2) && p.furniture_max_m2 >= 0.0,
          "furniture_max_m2 must be a finite number >= 0, got " + shortest(p.furniture_max_m2));
  require(in_range(p.thick_walls, 0.0, 1.0), "thick_walls must be in [0, 1], got " + shortest(p.thick_walls));
  require(in_range(p.thin_walls, 0.0, 1.0), "thin_walls must be in [0, 1], got " + shortest(p.thin_walls));
  require(p.thick_walls + p.thin_walls <= 1.0 + 1e-12, "thick_walls + thin_walls must be at most 1");
  require(p.wrong_cells >= 0, "wrong_cells must be >= 0, got " + std::to_string(p.wrong_cells));
  require(world.width >= 1 && world.height >= 1 &&
              world.cells.size() == static_cast<std::size_t>(world.width) * static_cast<std::size_t>(world.height),
          "the world map is empty or its cells do not match its size");
  require(std::isfinite(world.meta.resolution_m) && world.meta.resolution_m > 0.0 && world.meta.origin.allFinite(),
          "the world map's resolution or origin is invalid");
}

// ---- geometry ----

struct Geometry {
  double stretch_x = 0.0, stretch_y = 0.0, rotation_deg = 0.0;
  bool identity() const { return stretch_x == 0.0 && stretch_y == 0.0 && rotation_deg == 0.0; }
};

Geometry draw_geometry(const SketchParams& p) {
  std::mt19937_64 rng = stream(p.seed, Stream::kGeometry);
  // Always three draws, so that the stream's use does not depend on which options are on.
  const double ux = uniform(rng, -1.0, 1.0), uy = uniform(rng, -1.0, 1.0), ur = uniform(rng, -1.0, 1.0);
  Geometry g;
  g.stretch_x = p.stretch_x + p.random_stretch * ux;
  g.stretch_y = p.stretch_y + p.random_stretch * uy;
  g.rotation_deg = p.rotation_deg + p.random_rotation_deg * ur;
  return g;
}


double pixels_per_cell(const WorldMap& world, double cell_size_m) {
  const double k = cell_size_m / world.meta.resolution_m;
  const double nearest = std::round(k);
  if (nearest >= 1.0 && std::abs(k - nearest) <= kIntegerRatioTolerance * k) return nearest;
  return k;
}

// The sketch's linear distortion in (col, row) cell coordinates: turn (counter-clockwise as
// displayed, rows pointing down), then stretch along the sketch's own axes.
Eigen::Matrix2d distortion(const Geometry& g) {
  const double t = g.rotation_deg * std::numbers::pi / 180.0;
  Eigen::Matrix2d turn;
  turn << std::cos(t), std::sin(t), -std::sin(t), std::cos(t);
  return Eigen::Vector2d(1.0 + g.stretch_x, 1.0 + g.stretch_y).asDiagonal() * turn;
}

Eigen::Vector2d apply(const Eigen::Matrix<double, 2, 3>& a, const Eigen::Vector2d& x) {
  return a.leftCols<2>() * x + a.col(2);
}

// Of a 2x2 matrix: s_min * s_max = |det| and s_min^2 + s_max^2 = the squared Frobenius norm.
double smallest_singular_value(const Eigen::Matrix2d& m) {
  const double f = m.squaredNorm();
  const double det = std::abs(m.determinant());
  const double s_max = std::sqrt(0.5 * (f + std::sqrt(std::max(f * f - 4.0 * det * det, 0.0))));
  return s_max > 0.0 ? det / s_max : 0.0;
}

// ---- warp ----

struct Wave {
  Eigen::Vector2d k_per_m;  // 2*pi/wavelength along a random direction
  double phase = 0.0;
};

RegistrationWarp make_warp(const WorldMap& world, const SketchParams& p) {
  RegistrationWarp warp;
  if (p.warp_cells == 0.0) return warp;
  std::mt19937_64 rng = stream(p.seed, Stream::kWarp);
  std::array<std::array<Wave, kWarpWaves>, 2> waves{};
  for (auto& axis : waves) {
    for (Wave& w : axis) {
      const double dir = uniform(rng, 0.0, 2.0 * std::numbers::pi);
      const double wavelength = uniform(rng, 2.0, 4.0) * p.warp_length_m;
      w.k_per_m = Eigen::Vector2d(std::cos(dir), std::sin(dir)) * (2.0 * std::numbers::pi / wavelength);
      w.phase = uniform(rng, 0.0, 2.0 * std::numbers::pi);
    }
  }
  // The grid covers the whole image (any origin yaw), one step beyond it on the far sides.
  Eigen::Vector2d lo = world.world_of({0.0, 0.0}), hi = lo;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(world.width, 0.0), Eigen::Vector2d(0.0, world.height),
                                       Eigen::Vector2d(world.width, world.height)}) {
    lo = lo.cwiseMin(world.world_of(corner));
    hi = hi.cwiseMax(world.world_of(corner));
  }
  warp.step_m = p.warp_length_m / kWarpNodesPerLength;
  warp.x0_m = lo.x();
  warp.y0_m = lo.y();
  warp.cols = static_cast<int>(std::ceil((hi.x() - lo.x()) / warp.step_m)) + 1;
  warp.rows = static_cast<int>(std::ceil((hi.y() - lo.y()) / warp.step_m)) + 1;
  require(static_cast<double>(warp.cols) * warp.rows <= 4e6,
          "warp_length_m=" + shortest(p.warp_length_m) + " is too small for this world map");
  const auto nodes = static_cast<std::size_t>(warp.cols) * static_cast<std::size_t>(warp.rows);
  warp.dcol.resize(nodes);
  warp.drow.resize(nodes);
  for (int i = 0; i < warp.rows; ++i) {
    for (int j = 0; j < warp.cols; ++j) {
      const Eigen::Vector2d x(warp.x0_m + j * warp.step_m, warp.y0_m + i * warp.step_m);
      std::array<double, 2> v{};
      for (std::size_t a = 0; a < 2; ++a) {
        for (const Wave& w : waves[a]) v[a] += std::sin(w.k_per_m.dot(x) + w.phase);
        v[a] *= p.warp_cells / kWarpWaves;
      }
      const std::size_t n = static_cast<std::size_t>(i) * static_cast<std::size_t>(warp.cols) +
                            static_cast<std::size_t>(j);
      warp.dcol[n] = v[0];
      warp.drow[n] = v[1];
    }
  }
  return warp;
}

// An upper bound on the warp's Lipschitz constant in cells per metre (2-norm): within one grid
// square the bilinear Jacobian's entries are bounded by the largest node difference along each
// axis divided by the step.
double warp_lipschitz(const RegistrationWarp& w) {
  if (w.empty()) return 0.0;
  double lip = 0.0;
  const auto at = [&w](const std::vector<double>& v, int i, int j) {
    return v[static_cast<std::size_t>(i) * static_cast<std::size_t>(w.cols) + static_cast<std::size_t>(j)];
  };
  for (int i = 0; i + 1 < w.rows; ++i) {
    for (int j = 0; j + 1 < w.cols; ++j) {
      double sq = 0.0;
      for (const std::vector<double>* v : {&w.dcol, &w.drow}) {
        const double dx = std::max(std::abs(at(*v, i, j + 1) - at(*v, i, j)),
                                   std::abs(at(*v, i + 1, j + 1) - at(*v, i + 1, j)));
        const double dy = std::max(std::abs(at(*v, i + 1, j) - at(*v, i, j)),
                                   std::abs(at(*v, i + 1, j + 1) - at(*v, i, j + 1)));
        sq += dx * dx + dy * dy;
      }
      lip = std::max(lip, std::sqrt(sq) / w.step_m);
    }
  }
  return lip;
}

// ---- furniture ----

int drop_furniture(WorldMap& world, const SketchParams& p) {
  const int w = world.width, h = world.height;
  std::vector<int> label(world.cells.size(), -1);
  struct Component {
    std::size_t size = 0;
    bool touches_unknown = false;
  };
  std::vector<Component> comps;
  std::vector<std::size_t> queue;
  for (std::size_t start = 0; start < world.cells.size(); ++start) {
    if (world.cells[start] != Cell::kOccupied || label[start] >= 0) continue;
    const int id = static_cast<int>(comps.size());
    comps.emplace_back();
    queue.assign(1, start);
    label[start] = id;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int r = static_cast<int>(queue[q] / static_cast<std::size_t>(w));
      const int c = static_cast<int>(queue[q] % static_cast<std::size_t>(w));
      ++comps[static_cast<std::size_t>(id)].size;
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || rr >= h || cc < 0 || cc >= w) {
            comps[static_cast<std::size_t>(id)].touches_unknown = true;  // beyond the image
            continue;
          }
          const std::size_t n = static_cast<std::size_t>(rr) * static_cast<std::size_t>(w) + static_cast<std::size_t>(cc);
          if (world.cells[n] == Cell::kUnknown) comps[static_cast<std::size_t>(id)].touches_unknown = true;
          if (world.cells[n] == Cell::kOccupied && label[n] < 0) {
            label[n] = id;
            queue.push_back(n);
          }
        }
      }
    }
  }
  if (comps.size() < 2) return 0;
  std::size_t largest = 0;
  for (std::size_t i = 1; i < comps.size(); ++i)
    if (comps[i].size > comps[largest].size) largest = i;
  const double pixel_m2 = world.meta.resolution_m * world.meta.resolution_m;
  std::mt19937_64 rng = stream(p.seed, Stream::kFurniture);
  std::vector<char> drop(comps.size(), 0);
  int dropped = 0;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    if (i == largest || comps[i].touches_unknown ||
        static_cast<double>(comps[i].size) * pixel_m2 > p.furniture_max_m2) continue;
    if (uniform01(rng) < p.drop_furniture) {
      drop[i] = 1;
      ++dropped;
    }
  }
  for (std::size_t n = 0; n < world.cells.size(); ++n)
    if (label[n] >= 0 && drop[static_cast<std::size_t>(label[n])]) world.cells[n] = Cell::kFree;
  return dropped;
}

// ---- rendering through affine + warp ----

struct CellBox {
  int col_begin = 0, row_begin = 0, cols = 0, rows = 0;
};

// The sketch cells covering the known pixels (or the whole image), through affine + warp.
CellBox sketch_extent(const WorldMap& world, const Eigen::Matrix<double, 2, 3>& affine,
                      const RegistrationWarp& warp, bool crop) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  const auto known = [&world, crop](int r, int c) {
    if (r < 0 || r >= world.height || c < 0 || c >= world.width) return false;
    return !crop || world.at(r, c) != Cell::kUnknown;
  };
  for (int r = 0; r <= world.height; ++r) {
    for (int c = 0; c <= world.width; ++c) {
      // Corner (c, r) belongs to pixels (r-1..r, c-1..c).
      if (!(known(r, c) || known(r - 1, c) || known(r, c - 1) || known(r - 1, c - 1))) continue;
      const Eigen::Vector2d x = world.world_of({c, r});
      const Eigen::Vector2d v = apply(affine, x) + warp.offset_at(x);
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  require(std::isfinite(lo.x()), "the world map has no known cell");
  // An edge within rounding of a cell boundary is on it (as derive: no sliver of a cell).
  const auto snap = [](double v) { return std::abs(v - std::round(v)) < kEdgeSnapCells ? std::round(v) : v; };
  const int margin = crop ? 1 : 0;
  CellBox box;
  box.col_begin = static_cast<int>(std::floor(snap(lo.x()))) - margin;
  box.row_begin = static_cast<int>(std::floor(snap(lo.y()))) - margin;
  const double cols = std::ceil(snap(hi.x())) + margin - box.col_begin;
  const double rows = std::ceil(snap(hi.y())) + margin - box.row_begin;
  require(cols <= CoarseMap::kMaxSideCells && rows <= CoarseMap::kMaxSideCells,
          "the sketch would be " + shortest(rows) + " x " + shortest(cols) + " cells, over " +
              std::to_string(CoarseMap::kMaxSideCells) + " a side; use a larger cell_size_m");
  box.cols = std::max(1, static_cast<int>(cols));
  box.rows = std::max(1, static_cast<int>(rows));
  return box;
}

// The world point whose sketch coordinates are v: x = L^-1 (v - t - warp(x)), a contraction.
Eigen::Vector2d world_of_sketch(const Eigen::Matrix2d& linv, const Eigen::Vector2d& t,
                                const RegistrationWarp& warp, const Eigen::Vector2d& v,
                                Eigen::Vector2d x) {
  if (warp.empty()) return linv * (v - t);
  for (int i = 0; i < kMaxInverseIterations; ++i) {
    const Eigen::Vector2d next = linv * (v - t - warp.offset_at(x));
    const bool done = (next - x).norm() < kInverseToleranceM;
    x = next;
    if (done) break;
  }
  return x;
}

CoarseMap render(const WorldMap& world, const Eigen::Matrix<double, 2, 3>& affine,
                 const RegistrationWarp& warp, const CellBox& box, int samples, double occupied_fraction) {
  const Eigen::Matrix2d linv = affine.leftCols<2>().inverse();
  const Eigen::Vector2d t = affine.col(2);
  const Eigen::Matrix<double, 2, 3> to_pixel = world_to_pixel(world);
  CoarseMap map(box.rows, box.cols);
  const double threshold = occupied_fraction * samples * samples - kFractionTolerance * samples * samples;
  for (int r = 0; r < box.rows; ++r) {
    for (int c = 0; c < box.cols; ++c) {
      const Eigen::Vector2d centre(c + 0.5, r + 0.5);
      const Eigen::Vector2d x_centre = world_of_sketch(linv, t, warp, centre, linv * (centre - t));
      int occupied = 0;
      for (int i = 0; i < samples; ++i) {
        for (int j = 0; j < samples; ++j) {
          const Eigen::Vector2d v(c + (j + 0.5) / samples, r + (i + 0.5) / samples);
          const Eigen::Vector2d x = world_of_sketch(linv, t, warp, v, x_centre + linv * (v - centre));
          const Eigen::Vector2d px = apply(to_pixel, x);
          const double pc = std::floor(px.x()), pr = std::floor(px.y());
          const bool inside = pc >= 0.0 && pr >= 0.0 && pc < world.width && pr < world.height;
          if (!inside || world.at(static_cast<int>(pr), static_cast<int>(pc)) != Cell::kFree) ++occupied;
        }
      }
      map.set({r, c}, occupied >= threshold ? Cell::kOccupied : Cell::kFree);
    }
  }
  return map;
}

// ---- cell-level distortions ----

bool on_border(const CoarseMap& m, CellIndex c) {
  return c.row == 0 || c.col == 0 || c.row == m.rows() - 1 || c.col == m.cols() - 1;
}

bool occupied_at(const CoarseMap& m, CellIndex c) { return m.in_bounds(c) && m.at(c) == Cell::kOccupied; }
bool free_at(const CoarseMap& m, CellIndex c) { return m.in_bounds(c) && m.at(c) == Cell::kFree; }

// 4-connected components of occupied cells, as lists of cells in row-major order of first cell.
std::vector<std::vector<CellIndex>> strokes(const CoarseMap& m) {
  std::vector<int> label(m.cells().size(), -1);
  std::vector<std::vector<CellIndex>> out;
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) {
      if (!occupied_at(m, {r, c}) || label[m.index({r, c})] >= 0) continue;
      std::vector<CellIndex> cells{{r, c}};
      label[m.index({r, c})] = static_cast<int>(out.size());
      for (std::size_t q = 0; q < cells.size(); ++q) {
        std::array<CellIndex, 4> nb{};
        const int n = m.neighbours4(cells[q], nb);
        for (int k = 0; k < n; ++k) {
          if (m.at(nb[static_cast<std::size_t>(k)]) != Cell::kOccupied || label[m.index(nb[static_cast<std::size_t>(k)])] >= 0) continue;
          label[m.index(nb[static_cast<std::size_t>(k)])] = static_cast<int>(out.size());
          cells.push_back(nb[static_cast<std::size_t>(k)]);
        }
      }
      out.push_back(std::move(cells));
    }
  }
  return out;
}

CellIndex offset(CellIndex c, int dr, int dc) { return {c.row + dr, c.col + dc}; }

void thicken(CoarseMap& m, const std::vector<CellIndex>& stroke, int dv, int dh) {
  for (const auto& [dr, dc] : {std::pair{dv, 0}, std::pair{0, dh}}) {
    std::vector<CellIndex> grow;
    for (const CellIndex c : stroke)
      if (free_at(m, offset(c, dr, dc))) grow.push_back(offset(c, dr, dc));
    for (const CellIndex c : grow) m.set(c, Cell::kOccupied);
  }
}

// Removes the layer facing (dr, dc) wherever a wall running across that direction is at least two
// cells thick; a one-cell wall, a wall's end and the border are kept.
void thin(CoarseMap& m, const std::vector<CellIndex>& stroke, int dv, int dh) {
  for (const auto& [dr, dc] : {std::pair{dv, 0}, std::pair{0, dh}}) {
    std::vector<CellIndex> remove;
    for (const CellIndex c : stroke) {
      if (on_border(m, c) || !occupied_at(m, c)) continue;
      const bool across = occupied_at(m, offset(c, dc, dr)) || occupied_at(m, offset(c, -dc, -dr));
      if (free_at(m, offset(c, dr, dc)) && occupied_at(m, offset(c, -dr, -dc)) && across) remove.push_back(c);
    }
    for (const CellIndex c : remove) m.set(c, Cell::kFree);
  }
}

void draw_walls(CoarseMap& m, const SketchParams& p, SketchDraws& draws) {
  if (p.thick_walls == 0.0 && p.thin_walls == 0.0) return;
  std::mt19937_64 rng = stream(p.seed, Stream::kWalls);
  for (const std::vector<CellIndex>& stroke : strokes(m)) {
    const double u = uniform01(rng);
    const int dv = (rng() >> 63) != 0 ? 1 : -1;  // the side the pen leans to, per axis
    const int dh = (rng() >> 63) != 0 ? 1 : -1;
    if (u < p.thick_walls) {
      thicken(m, stroke, dv, dh);
      ++draws.strokes_thickened;
    } else if (u < p.thick_walls + p.thin_walls) {
      thin(m, stroke, dv, dh);
      ++draws.strokes_thinned;
    }
  }
}

void flip_cells(CoarseMap& m, const SketchParams& p, SketchDraws& draws) {
  if (p.wrong_cells == 0) return;
  std::vector<CellIndex> candidates;
  for (int r = 1; r + 1 < m.rows(); ++r)
    for (int c = 1; c + 1 < m.cols(); ++c) candidates.push_back({r, c});
  std::mt19937_64 rng = stream(p.seed, Stream::kWrongCells);
  std::size_t free_cells = m.count(Cell::kFree);
  std::size_t n = candidates.size();
  for (int k = 0; k < p.wrong_cells; ++k) {
    for (;;) {
      require(n > 0, "wrong_cells=" + std::to_string(p.wrong_cells) + " is more than the " +
                         std::to_string(candidates.size()) + " cells off the border that can be flipped");
      const std::size_t i = uniform_index(rng, n);
      const CellIndex c = candidates[i];
      std::swap(candidates[i], candidates[--n]);  // each cell flips at most once
      if (m.at(c) == Cell::kFree && free_cells == 1) continue;  // never the last free cell
      if (m.at(c) == Cell::kFree) {
        m.set(c, Cell::kOccupied);
        --free_cells;
      } else {
        m.set(c, Cell::kFree);
        ++free_cells;
      }
      ++draws.cells_flipped;
      break;
    }
  }
}

MapMetadata sketch_metadata(const WorldMap& world, const SketchParams& p, const SketchDraws& draws) {
  MapMetadata meta;
  if (p.record_nominal_cell_size) meta.nominal_cell_size_m = p.cell_size_m;
  meta.source = !p.world_name.empty() ? p.world_name : world.meta.image.filename().string();
  meta.processing = sketch_processing_line(p, draws);
  return meta;
}

}  // namespace

std::string sketch_processing_line(const SketchParams& p, const SketchDraws& d) {
  return "sketch seed=" + std::to_string(p.seed) + " cell_size_m=" + shortest(p.cell_size_m) +
         " occupied_fraction=" + shortest(p.occupied_fraction) +
         " crop_to_known=" + (p.crop_to_known ? "1" : "0") + " stretch_x=" + shortest(p.stretch_x) +
         " stretch_y=" + shortest(p.stretch_y) + " random_stretch=" + shortest(p.random_stretch) +
         " rotation_deg=" + shortest(p.rotation_deg) + " random_rotation_deg=" + shortest(p.random_rotation_deg) +
         " warp_cells=" + shortest(p.warp_cells) + " warp_length_m=" + shortest(p.warp_length_m) +
         " drop_furniture=" + shortest(p.drop_furniture) + " furniture_max_m2=" + shortest(p.furniture_max_m2) +
         " thick_walls=" + shortest(p.thick_walls) + " thin_walls=" + shortest(p.thin_walls) +
         " wrong_cells=" + std::to_string(p.wrong_cells) + " drawn_stretch_x=" + shortest(d.stretch_x) +
         " drawn_stretch_y=" + shortest(d.stretch_y) + " drawn_rotation_deg=" + shortest(d.rotation_deg);
}

Sketch make_sketch(const WorldMap& input, const SketchParams& p) {
  check_params(input, p);
  Sketch out;
  const Geometry g = draw_geometry(p);
  out.draws.stretch_x = g.stretch_x;
  out.draws.stretch_y = g.stretch_y;
  out.draws.rotation_deg = g.rotation_deg;

  WorldMap world = input;
  out.draws.furniture_dropped = drop_furniture(world, p);
  out.warp = make_warp(world, p);

  if (g.identity() && out.warp.empty()) {
    DeriveParams dp;
    dp.cell_size_m = p.cell_size_m;
    dp.occupied_fraction = p.occupied_fraction;
    dp.crop_to_known = p.crop_to_known;
    DerivedMap derived = derive_coarse_map(world, dp);
    out.map = std::move(derived.map);
    out.affine = derived.affine;
  } else {
    const double k = pixels_per_cell(world, p.cell_size_m);
    const Eigen::Matrix<double, 2, 3> base = world_to_pixel(world) / k;
    const Eigen::Matrix2d m = distortion(g);
    out.affine.leftCols<2>() = m * base.leftCols<2>();
    out.affine.col(2) = m * base.col(2);
    const Eigen::Matrix2d linear = out.affine.leftCols<2>();
    const double sigma_min = smallest_singular_value(linear);
    const double contraction = warp_lipschitz(out.warp) / sigma_min;
    require(contraction <= kMaxWarpContraction,
            "warp_cells=" + shortest(p.warp_cells) + " over warp_length_m=" + shortest(p.warp_length_m) +
                " is too strong at this cell size and stretch (it could fold the map); lower warp_cells or "
                "raise warp_length_m");
    const CellBox box = sketch_extent(world, out.affine, out.warp, p.crop_to_known);
    out.affine(0, 2) -= box.col_begin;
    out.affine(1, 2) -= box.row_begin;
    // Sample spacing at most half a world pixel, so that one-pixel walls are seen.
    const double pixels_per_step = k / std::min(1.0 + g.stretch_x, 1.0 + g.stretch_y) * (1.0 + contraction);
    const int samples = std::clamp(static_cast<int>(std::ceil(2.0 * pixels_per_step)), kMinSamplesPerSide,
                                   kMaxSamplesPerSide);
    out.map = render(world, out.affine, out.warp, box, samples, p.occupied_fraction);
  }

  draw_walls(out.map, p, out.draws);
  flip_cells(out.map, p, out.draws);
  require(out.map.count(Cell::kFree) > 0, "the sketch has no free cell");
  out.map.metadata() = sketch_metadata(input, p, out.draws);
  return out;
}

Registration sketch_registration(const Sketch& sketch) {
  Registration reg;
  reg.affine = sketch.affine;
  reg.warp = sketch.warp;
  return reg;
}

std::array<double, 2> metres_per_cell(const Registration& reg) {
  const Eigen::Matrix2d inv = reg.affine.leftCols<2>().inverse();
  return {inv.col(0).norm(), inv.col(1).norm()};
}

}  // namespace cmn
