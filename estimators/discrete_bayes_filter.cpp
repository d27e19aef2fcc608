#include "estimators/discrete_bayes_filter.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Core>

namespace cmn {
namespace {

void validate(const DbfParams& params, Heading known) {
  if (!(params.gamma > 0.0) || !std::isfinite(params.gamma)) {
    throw std::invalid_argument("discrete Bayes filter: gamma must be finite and > 0, got " +
                                std::to_string(params.gamma));
  }
  if (!(params.occupied_saturation > 0.0 && params.occupied_saturation <= 1.0)) {
    throw std::invalid_argument("discrete Bayes filter: occupied_saturation must be in (0, 1], got " +
                                std::to_string(params.occupied_saturation));
  }
  if (!(params.likelihood_floor > 0.0 && params.likelihood_floor < 1.0)) {
    throw std::invalid_argument("discrete Bayes filter: likelihood_floor must be in (0, 1), got " +
                                std::to_string(params.likelihood_floor));
  }
  if (params.patch_cells != 3 && params.patch_cells != 5 && params.patch_cells != 7) {
    throw std::invalid_argument("discrete Bayes filter: patch_cells must be 3, 5 or 7, got " +
                                std::to_string(params.patch_cells));
  }
  if (params.known_heading && static_cast<int>(known) > 3) {
    throw std::invalid_argument("discrete Bayes filter: the known heading is not E, N, W or S");
  }
}

void check_probability(double v, const char* what) {
  if (!(v >= 0.0 && v <= 1.0)) {
    throw std::invalid_argument(std::string("discrete Bayes filter: ") + what +
                                " must be in [0, 1], got " + std::to_string(v));
  }
}

// Block of pixel i of n along one axis, for a k x k patch: pixel i belongs to block floor(k i / n).
int block_of(int i, int n, int k) { return k * i / n; }

// Block index (k * row + col) that O's pixel (r, c) falls in once O is rotated so that the
// robot's forward (O's +col) points along h: E as is, N 90° counter-clockwise, W 180°, S 90°
// clockwise.
int rotated_block(int r, int c, int n, int k, Heading h) {
  const int fr = n - 1 - r;
  const int fc = n - 1 - c;
  switch (h) {
    case Heading::kEast: return k * block_of(r, n, k) + block_of(c, n, k);    // (r, c)
    case Heading::kNorth: return k * block_of(fc, n, k) + block_of(r, n, k);  // (n-1-c, r)
    case Heading::kWest: return k * block_of(fr, n, k) + block_of(fc, n, k);  // (n-1-r, n-1-c)
    case Heading::kSouth: return k * block_of(c, n, k) + block_of(fr, n, k);  // (c, n-1-r)
  }
  return 0;
}

// Cuts of one axis into segments on which both block_of(i) and block_of(n-1-i) are constant, so
// that every rotation maps a whole segment rectangle into a single block. At most 2k - 1 segments.
struct AxisSegments {
  std::array<int, 2 * 7> cut{};  // segment j is [cut[j], cut[j+1]); k <= 7
  int count = 0;
};

AxisSegments axis_segments(int n, int k) {
  AxisSegments s;
  s.cut[0] = 0;
  for (int i = 1; i < n; ++i) {
    const bool changes = block_of(i, n, k) != block_of(i - 1, n, k) ||
                         block_of(n - 1 - i, n, k) != block_of(n - i, n, k);
    if (changes) s.cut[static_cast<std::size_t>(++s.count)] = i;
  }
  s.cut[static_cast<std::size_t>(++s.count)] = n;
  return s;
}

struct RectSums {
  double s1 = 0.0;
  double s2 = 0.0;
  double raw = 0.0;  // of the unclamped values: non-finite iff some pixel is
};

// A belief value below this (about 4e-289) is set to 0. Such a state is gone for good anyway (at
// the default floor, climbing back takes some 48 perfect measurements), and flushing here keeps
// every product in measure, predict_forward and mix_uniform clear of subnormal numbers, which
// cost some CPUs a hundred cycles per operation. Branch-free: which values are tiny is random.
constexpr double kFlushBelow = std::numeric_limits<double>::min() * 0x1p64;

double flushed(double v) {
  const std::uint64_t keep = 0 - static_cast<std::uint64_t>(v >= kFlushBelow);
  return std::bit_cast<double>(std::bit_cast<std::uint64_t>(v) & keep);
}

using ArrayMap = Eigen::Map<Eigen::ArrayXd>;
using ConstArrayMap = Eigen::Map<const Eigen::ArrayXd>;

ArrayMap as_array(std::vector<double>& v) {
  return {v.data(), static_cast<Eigen::Index>(v.size())};
}
ConstArrayMap as_array(const std::vector<double>& v) {
  return {v.data(), static_cast<Eigen::Index>(v.size())};
}

RectSums rect_sums(const LocalOccupancy& obs, int r0, int r1, int c0, int c1, bool binarize) {
  const float* data = obs.data().data();
  const std::size_t n = static_cast<std::size_t>(obs.size_px());
  RectSums out;
  for (int r = r0; r < r1; ++r) {
    const float* row = data + static_cast<std::size_t>(r) * n;
    double s1 = 0.0;
    double s2 = 0.0;
    double raw = 0.0;
    for (int c = c0; c < c1; ++c) {
      const double v = row[c];
      raw += v;
      const double o = binarize ? (v >= 0.5 ? 1.0 : 0.0) : std::clamp(v, 0.0, 1.0);
      s1 += o;
      s2 += o * o;
    }
    out.s1 += s1;
    out.s2 += s2;
    out.raw += raw;
  }
  return out;
}

}  // namespace

DiscreteBayesFilter::DiscreteBayesFilter(const CoarseMap& map, const DbfParams& params,
                                         Heading known)
    : params_(params),
      layers_(params.known_heading ? 1 : kMaxLayers),
      rows_(map.rows()),
      cols_(map.cols()),
      known_(known) {
  validate(params, known);
  free_.resize(cell_count());
  for (std::size_t i = 0; i < cell_count(); ++i) {
    free_[i] = map.cells()[i] == Cell::kFree ? 1 : 0;  // unknown counts as occupied
    free_cells_ += free_[i];
  }
  if (free_cells_ == 0) {
    throw std::invalid_argument("discrete Bayes filter: the map has no free cell");
  }
  build_codes_and_moves(map);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    belief_[l].assign(cell_count(), 0.0);
    likelihood_[l].assign(cell_count(), 1.0);
  }
  scratch_.assign(cell_count(), 0.0);
  reset_uniform();
}

void DiscreteBayesFilter::build_codes_and_moves(const CoarseMap& map) {
  code_.assign(cell_count(), 0);
  for (std::size_t l = 0; l < layer_count(); ++l) can_move_[l].assign(cell_count(), 0.0);
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const CellIndex cell{r, c};
      const std::size_t i = map.index(cell);
      const int k = params_.patch_cells, half = k / 2;
      std::uint64_t code = 0;
      for (int b = 0; b < k * k; ++b) {
        if (map.is_free({r - half + b / k, c - half + b % k})) code |= std::uint64_t{1} << b;
      }
      code_[i] = code;
      for (int l = 0; l < layers_; ++l) {
        const bool moves = free_[i] != 0 && map.is_free(step(cell, layer_heading(l)));
        can_move_[static_cast<std::size_t>(l)][i] = moves ? 1.0 : 0.0;
      }
    }
  }
  for (int l = 0; l < layers_; ++l) {
    const CellIndex next = step({0, 0}, layer_heading(l));
    step_offset_[static_cast<std::size_t>(l)] =
        static_cast<std::ptrdiff_t>(next.row) * cols_ + next.col;
  }
}

int DiscreteBayesFilter::layers() const { return layers_; }
int DiscreteBayesFilter::rows() const { return rows_; }
int DiscreteBayesFilter::cols() const { return cols_; }

Heading DiscreteBayesFilter::layer_heading(int l) const {
  check_layer(l);
  return params_.known_heading ? known_ : static_cast<Heading>(l);
}

void DiscreteBayesFilter::check_layer(int layer) const {
  if (layer < 0 || layer >= layers_) {
    throw std::out_of_range("discrete Bayes filter: layer " + std::to_string(layer) +
                            " is outside 0.." + std::to_string(layers_ - 1));
  }
}

void DiscreteBayesFilter::reset_uniform() {
  const double p = 1.0 / (static_cast<double>(free_cells_) * layers_);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    std::vector<double>& b = belief_[l];
    for (std::size_t i = 0; i < cell_count(); ++i) b[i] = p * free_[i];
  }
}

void DiscreteBayesFilter::block_sums(const LocalOccupancy& obs,
                                     std::array<BlockSums, kMaxLayers>& sums) const {
  const int n = obs.size_px();
  const int k = params_.patch_cells;
  const AxisSegments seg = axis_segments(n, k);
  double raw = 0.0;
  for (int sr = 0; sr < seg.count; ++sr) {
    const int r0 = seg.cut[static_cast<std::size_t>(sr)];
    const int r1 = seg.cut[static_cast<std::size_t>(sr + 1)];
    for (int sc = 0; sc < seg.count; ++sc) {
      const int c0 = seg.cut[static_cast<std::size_t>(sc)];
      const int c1 = seg.cut[static_cast<std::size_t>(sc + 1)];
      const RectSums rect = rect_sums(obs, r0, r1, c0, c1, params_.binarize);
      const double area = static_cast<double>(r1 - r0) * (c1 - c0);
      raw += rect.raw;
      for (int l = 0; l < layers_; ++l) {
        BlockSums& s = sums[static_cast<std::size_t>(l)];
        const auto b = static_cast<std::size_t>(rotated_block(r0, c0, n, k, layer_heading(l)));
        s.s1[b] += rect.s1;
        s.s2[b] += rect.s2;
        s.area[b] += area;
      }
    }
  }
  if (!std::isfinite(raw)) {
    throw std::invalid_argument(
        "discrete Bayes filter: the local occupancy has a non-finite pixel");
  }
}

// For an upscaled patch u (0/1 per block) the squared error over block b is
// sum (o - u)² = s2 - 2 u s1 + u area, so a code's error is the sum of s2 plus, for each free
// block, (area - 2 s1).
// Per block: the error if its map cell is occupied (saturated, see the header) and the change
// when it is free instead, sum (1 - o)^2 = area - 2 s1 + s2, minus the occupied error. A patch's
// squared error is then `base` plus the deltas of its free blocks.
void DiscreteBayesFilter::block_errors(const BlockSums& sums, BlockErrors& out) const {
  out.base = 0.0;
  for (std::size_t b = 0; b < static_cast<std::size_t>(blocks()); ++b) {
    const double area = sums.area[b];
    const double occupied_fraction = area > 0.0 ? 1.0 - sums.s2[b] / area : 0.0;
    const double occupied_error =
        params_.occupied_saturation >= 1.0
            ? sums.s2[b]
            : area * std::max(0.0, 1.0 - occupied_fraction / params_.occupied_saturation);
    out.free_minus_occupied[b] = area - 2.0 * sums.s1[b] + sums.s2[b] - occupied_error;
    out.base += occupied_error;
  }
}

double DiscreteBayesFilter::likelihood_of_error(double sse, double pixels) const {
  const double agreement = std::clamp(1.0 - sse / pixels, 0.0, 1.0);
  return std::max(params_.likelihood_floor, std::pow(agreement, params_.gamma));
}

// 3x3 patches have 512 codes: score each once, then a lookup per cell.
void DiscreteBayesFilter::fill_code_table(const BlockErrors& err, double pixels,
                                          CodeTable& table) const {
  std::array<double, kPatchCodes> sse{};
  sse[0] = err.base;
  for (int code = 1; code < kPatchCodes; ++code) {
    const int low = code & -code;  // lowest set bit; the rest is a smaller, finished code
    const auto b = static_cast<std::size_t>(std::countr_zero(static_cast<unsigned>(low)));
    sse[static_cast<std::size_t>(code)] = sse[static_cast<std::size_t>(code ^ low)] + err.free_minus_occupied[b];
  }
  for (std::size_t code = 0; code < table.size(); ++code) table[code] = likelihood_of_error(sse[code], pixels);
}

// Wider patches have too many codes for a table: each cell sums the deltas of its free blocks.
double DiscreteBayesFilter::wide_patch_likelihood(const BlockErrors& err, std::uint64_t code,
                                                  double pixels) const {
  double sse = err.base;
  for (; code != 0; code &= code - 1) sse += err.free_minus_occupied[static_cast<std::size_t>(std::countr_zero(code))];
  return likelihood_of_error(sse, pixels);
}

void DiscreteBayesFilter::measure(const LocalOccupancy& obs) {
  const int n = obs.size_px();
  if (n < 3 || obs.data().size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(n)) {
    throw std::invalid_argument("discrete Bayes filter: the local occupancy must be square with "
                                "a side of at least 3 px, got size_px " + std::to_string(n));
  }
  std::array<BlockSums, kMaxLayers> sums{};
  block_sums(obs, sums);  // throws before the belief is touched
  const double pixels = static_cast<double>(n) * n;
  for (std::size_t l = 0; l < layer_count(); ++l) {
    BlockErrors err;
    block_errors(sums[l], err);
    double* lik = likelihood_[l].data();
    double* b = belief_[l].data();
    if (params_.patch_cells == 3) {
      fill_code_table(err, pixels, code_table_[l]);
      const CodeTable& table = code_table_[l];
      for (std::size_t i = 0; i < cell_count(); ++i) lik[i] = table[code_[i]];
    } else {
      for (std::size_t i = 0; i < cell_count(); ++i) lik[i] = wide_patch_likelihood(err, code_[i], pixels);
    }
    for (std::size_t i = 0; i < cell_count(); ++i) b[i] = flushed(b[i] * lik[i]);
  }
  normalise(total_mass());
}

// Branch-free, since on a real map which cells can move is unpredictable: moved = p_move *
// can_move * belief leaves every cell and lands offset cells further on. A cell with can_move 1
// has its next cell on the map, so a shifted copy never wraps across a row or off the ends.
void DiscreteBayesFilter::predict_forward(double p_move) {
  check_probability(p_move, "p_move");
  const auto n = static_cast<Eigen::Index>(cell_count());
  for (std::size_t l = 0; l < layer_count(); ++l) {
    ArrayMap b = as_array(belief_[l]);
    ArrayMap moved = as_array(scratch_);
    moved = p_move * as_array(can_move_[l]) * b;
    b -= moved;
    const Eigen::Index offset = step_offset_[l];
    const Eigen::Index kept = n - std::abs(offset);  // cells whose next index is on the array
    if (offset > 0) {
      b.tail(kept) += moved.head(kept);
    } else {
      b.head(kept) += moved.tail(kept);
    }
  }
  normalise(total_mass());
}

void DiscreteBayesFilter::predict_turn(Turn turn) {
  if (params_.known_heading) return;
  std::array<std::vector<double>, kMaxLayers> turned;  // empty vectors: no allocation
  for (int l = 0; l < layers_; ++l) {
    const Heading from = layer_heading(l);
    const Heading to = turn == Turn::kLeft ? turned_left(from) : turned_right(from);
    turned[static_cast<std::size_t>(to)] = std::move(belief_[static_cast<std::size_t>(l)]);
  }
  belief_ = std::move(turned);
}

void DiscreteBayesFilter::mix_uniform(double w) {
  check_probability(w, "the uniform mixing weight");
  const double u = w / (static_cast<double>(free_cells_) * layers_);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    std::vector<double>& b = belief_[l];
    // Non-free cells hold 0, so they stay at 0 without a branch.
    for (std::size_t i = 0; i < cell_count(); ++i) b[i] = (1.0 - w) * b[i] + u * free_[i];
  }
  normalise(total_mass());
}

double DiscreteBayesFilter::total_mass() const {
  double total = 0.0;
  for (std::size_t l = 0; l < layer_count(); ++l) total += as_array(belief_[l]).sum();
  return total;
}

void DiscreteBayesFilter::normalise(double total) {
  // Below the smallest normal double, 1 / total would overflow: the belief has underflowed.
  if (!(total >= std::numeric_limits<double>::min()) || !std::isfinite(total)) {
    reset_uniform();
    return;
  }
  const double scale = 1.0 / total;
  for (std::size_t l = 0; l < layer_count(); ++l) as_array(belief_[l]) *= scale;
}

Hypothesis DiscreteBayesFilter::best() const {
  Hypothesis out;
  out.p = -1.0;
  for (int l = 0; l < layers_; ++l) {
    const std::vector<double>& b = belief_[static_cast<std::size_t>(l)];
    for (std::size_t i = 0; i < cell_count(); ++i) {
      if (b[i] <= out.p) continue;  // strict: the first maximum in (layer, row, col) order wins
      out.p = b[i];
      out.heading = layer_heading(l);
      out.cell = {static_cast<int>(i / cols_), static_cast<int>(i % cols_)};
    }
  }
  return out;
}

std::size_t DiscreteBayesFilter::top_k(std::span<Hypothesis> out) const {
  // Heap of the best k so far with the worst on top, ordered by p then by (layer, row, col).
  // With a known heading there is one layer, so comparing headings orders layers in both modes.
  const auto better = [](const Hypothesis& a, const Hypothesis& b) {
    if (a.p != b.p) return a.p > b.p;
    if (a.heading != b.heading) return a.heading < b.heading;
    if (a.cell.row != b.cell.row) return a.cell.row < b.cell.row;
    return a.cell.col < b.cell.col;
  };
  const std::size_t k = std::min(out.size(), free_cells_ * layer_count());
  if (k == 0) return 0;
  std::size_t kept = 0;
  for (int l = 0; l < layers_; ++l) {
    const std::vector<double>& b = belief_[static_cast<std::size_t>(l)];
    const Heading heading = layer_heading(l);
    for (std::size_t i = 0; i < cell_count(); ++i) {
      if (free_[i] == 0) continue;
      const Hypothesis h{heading,
                         {static_cast<int>(i / cols_), static_cast<int>(i % cols_)}, b[i]};
      if (kept < k) {
        out[kept++] = h;
        std::push_heap(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(kept), better);
      } else if (better(h, out[0])) {
        std::pop_heap(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), better);
        out[k - 1] = h;
        std::push_heap(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), better);
      }
    }
  }
  std::sort_heap(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), better);
  return k;
}

double DiscreteBayesFilter::entropy() const {
  double h = 0.0;
  for (std::size_t l = 0; l < layer_count(); ++l) {
    for (const double p : belief_[l]) {
      if (p > 0.0) h -= p * std::log(p);
    }
  }
  return h;
}

double DiscreteBayesFilter::mass_of(CellIndex c) const {
  if (c.row < 0 || c.row >= rows_ || c.col < 0 || c.col >= cols_) return 0.0;
  const std::size_t i = static_cast<std::size_t>(c.row) * cols_ + c.col;
  double m = 0.0;
  for (std::size_t l = 0; l < layer_count(); ++l) m += belief_[l][i];
  return m;
}

std::span<const double> DiscreteBayesFilter::belief(int layer) const {
  check_layer(layer);
  return belief_[static_cast<std::size_t>(layer)];
}

std::span<const double> DiscreteBayesFilter::likelihood(int layer) const {
  check_layer(layer);
  return likelihood_[static_cast<std::size_t>(layer)];
}

}  // namespace cmn
