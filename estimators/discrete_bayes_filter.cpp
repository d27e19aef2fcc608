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
  if (!(params.wall_crossing_penalty > 0.0 && params.wall_crossing_penalty <= 1.0)) {
    throw std::invalid_argument("discrete Bayes filter: wall_crossing_penalty must be in (0, 1], got " +
                                std::to_string(params.wall_crossing_penalty));
  }
  if (!(params.prune_below_max >= 0.0 && params.prune_below_max <= 1e-3)) {
    throw std::invalid_argument("discrete Bayes filter: prune_below_max must be in [0, 1e-3], got " +
                                std::to_string(params.prune_below_max));
  }
  if (params.subcells < 1 || params.subcells > 4) {
    throw std::invalid_argument("discrete Bayes filter: subcells must be 1..4, got " +
                                std::to_string(params.subcells));
  }
  if (params.subcells > 1 && params.patch_cells > 5) {
    throw std::invalid_argument("discrete Bayes filter: sub-cells need patch_cells 3 or 5, got " +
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

// The smallest pixel i with k i >= j n: where block j starts (j may be negative).
int first_pixel_of_block(int j, int n, int k) {
  const int a = j * n;
  return a >= 0 ? (a + k - 1) / k : -((-a) / k);
}

// The pixel shift of sub-cell q of s along one axis: its centre's offset from the cell centre,
// (q + 0.5) / s - 0.5 cells, in pixels of an n-pixel grid spanning k cells.
int subcell_shift_px(int q, int s, int n, int k) {
  const double offset_cells = (q + 0.5) / s - 0.5;
  return static_cast<int>(std::lround(offset_cells * n / k));
}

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
  double known = 0.0;  // pixels that are not kOccupancyUnknown
  double raw = 0.0;    // of the unclamped values: non-finite iff some pixel is
};

// A pixel as compared (clamped, or thresholded with `binarize`), or nothing when it is unknown.
bool compared(float v, bool binarize, double& o) {
  if (v == kOccupancyUnknown) return false;
  o = binarize ? (v >= 0.5f ? 1.0 : 0.0) : std::clamp(static_cast<double>(v), 0.0, 1.0);
  return true;
}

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
    double known = 0.0;
    double raw = 0.0;
    for (int c = c0; c < c1; ++c) {
      raw += row[c];
      double o = 0.0;
      if (!compared(row[c], binarize, o)) continue;
      s1 += o;
      s2 += o * o;
      known += 1.0;
    }
    out.s1 += s1;
    out.s2 += s2;
    out.known += known;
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
  if (params.gamma == std::floor(params.gamma) && params.gamma <= 64.0) integer_gamma_ = static_cast<int>(params.gamma);
  const int s = params_.subcells;
  frows_ = rows_ * s;
  fcols_ = cols_ * s;
  coarse_free_.resize(cell_count());
  for (std::size_t i = 0; i < cell_count(); ++i) {
    coarse_free_[i] = map.cells()[i] == Cell::kFree ? 1 : 0;  // unknown counts as occupied
    coarse_free_cells_ += coarse_free_[i];
  }
  if (coarse_free_cells_ == 0) {
    throw std::invalid_argument("discrete Bayes filter: the map has no free cell");
  }
  free_.resize(fine_count());
  for (int r = 0; r < frows_; ++r)
    for (int c = 0; c < fcols_; ++c)
      free_[static_cast<std::size_t>(r) * fcols_ + c] =
          coarse_free_[static_cast<std::size_t>(r / s) * cols_ + c / s];
  free_cells_ = coarse_free_cells_ * static_cast<std::size_t>(s * s);
  build_codes_and_moves(map);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    belief_[l].assign(fine_count(), 0.0);
    likelihood_[l].assign(fine_count(), 1.0);
    if (s > 1) {
      coarse_belief_[l].assign(cell_count(), 0.0);
      coarse_likelihood_[l].assign(cell_count(), 1.0);
    }
  }
  scratch_.assign(fine_count(), 0.0);
  if (s > 1) {
    const std::size_t side = static_cast<std::size_t>(LocalOccupancyParams{}.size_px) + 1;
    integral0_.reserve(side * side);
    integral1_.reserve(side * side);
    integral2_.reserve(side * side);
  }
  reset_uniform();
}

void DiscreteBayesFilter::build_codes_and_moves(const CoarseMap& map) {
  code_.assign(cell_count(), 0);
  const int w = window(), half = w / 2;
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      std::uint64_t code = 0;
      for (int b = 0; b < w * w; ++b) {
        if (map.is_free({r - half + b / w, c - half + b % w})) code |= std::uint64_t{1} << b;
      }
      code_[map.index({r, c})] = code;
    }
  }
  const auto fine_free = [&](int r, int c) {
    return r >= 0 && c >= 0 && r < frows_ && c < fcols_ &&
           free_[static_cast<std::size_t>(r) * fcols_ + c] != 0;
  };
  for (int l = 0; l < layers_; ++l) {
    const auto li = static_cast<std::size_t>(l);
    const CellIndex next = step({0, 0}, layer_heading(l));
    const std::ptrdiff_t offset = static_cast<std::ptrdiff_t>(next.row) * fcols_ + next.col;
    step_offset_[li] = offset;
    can_move_[li].assign(fine_count(), 0.0);
    run_[li].assign(fine_count(), 0);
    // Visit each state after the one ahead of it, so that run = 1 + the run of the next state.
    const auto visit = [&](std::size_t i) {
      const int r = static_cast<int>(i) / fcols_, c = static_cast<int>(i) % fcols_;
      if (!fine_free(r, c) || !fine_free(r + next.row, c + next.col)) return;
      can_move_[li][i] = 1.0;
      const auto ahead = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + offset);
      run_[li][i] = static_cast<std::uint8_t>(std::min(kMaxMoveStates, 1 + run_[li][ahead]));
    };
    if (offset > 0) {
      for (std::size_t i = fine_count(); i-- > 0;) visit(i);
    } else {
      for (std::size_t i = 0; i < fine_count(); ++i) visit(i);
    }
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
    for (std::size_t i = 0; i < fine_count(); ++i) b[i] = p * free_[i];
  }
  update_marginals();
}

void DiscreteBayesFilter::update_marginals() {
  const int s = params_.subcells;
  if (s == 1) return;
  for (std::size_t l = 0; l < layer_count(); ++l) {
    const std::vector<double>& fine = belief_[l];
    std::vector<double>& coarse = coarse_belief_[l];
    std::fill(coarse.begin(), coarse.end(), 0.0);
    for (int r = 0; r < frows_; ++r) {
      const double* row = fine.data() + static_cast<std::size_t>(r) * fcols_;
      double* out = coarse.data() + static_cast<std::size_t>(r / s) * cols_;
      for (int c = 0; c < cols_; ++c) {  // no division per state: it was a fifth of the time
        const double* q = row + static_cast<std::size_t>(c) * s;
        double sum = 0.0;
        for (int i = 0; i < s; ++i) sum += q[i];
        out[c] += sum;
      }
    }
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
      raw += rect.raw;
      for (int l = 0; l < layers_; ++l) {
        BlockSums& s = sums[static_cast<std::size_t>(l)];
        const auto b = static_cast<std::size_t>(rotated_block(r0, c0, n, k, layer_heading(l)));
        s.s1[b] += rect.s1;
        s.s2[b] += rect.s2;
        s.area[b] += rect.known;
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
void DiscreteBayesFilter::block_errors(const BlockSums& sums, int count, BlockErrors& out) const {
  out.base = 0.0;
  for (std::size_t b = 0; b < static_cast<std::size_t>(count); ++b) {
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

// The pixels compared: those of O that are known (every block's pixels together cover O once).
double DiscreteBayesFilter::known_pixels(const BlockSums& sums, int count) {
  double known = 0.0;
  for (std::size_t b = 0; b < static_cast<std::size_t>(count); ++b) known += sums.area[b];
  return known;
}

double DiscreteBayesFilter::likelihood_of_error(double sse, double pixels) const {
  if (!(pixels > 0.0)) return 1.0;  // nothing known: the measurement tells no state apart
  const double agreement = std::clamp(1.0 - sse / pixels, 0.0, 1.0);
  if (integer_gamma_ == 0) return std::max(params_.likelihood_floor, std::pow(agreement, params_.gamma));
  // A whole exponent by squaring: equal to pow to a few ulps, and pow was half of the sub-cell
  // measurement's time (perf, cmn-sim on mit_building31).
  double result = 1.0;
  double base = agreement;
  for (int e = integer_gamma_; e > 0; e >>= 1) {
    if (e & 1) result *= base;
    base *= base;
  }
  return std::max(params_.likelihood_floor, result);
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
// Per window row, the summed deltas of every w-bit row code, so that a cell's error costs w
// lookups (row_table_sse) instead of one per free block: on a 5 x 5 patch the measurement was
// mostly that loop.
void DiscreteBayesFilter::fill_row_tables(const BlockErrors& err) {
  const int w = window();
  const unsigned row_mask = (1u << w) - 1;
  for (int jr = 0; jr < w; ++jr) {
    double* t = row_table_.data() + static_cast<std::size_t>(jr) * kRowCodes;
    t[0] = 0.0;
    for (unsigned code = 1; code <= row_mask; ++code) {
      const unsigned low = code & (0u - code);
      t[code] = t[code ^ low] + err.free_minus_occupied[static_cast<std::size_t>(jr * w + std::countr_zero(low))];
    }
  }
}

namespace {

void check_square(const LocalOccupancy& obs) {
  const int n = obs.size_px();
  if (n < 3 || obs.data().size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(n)) {
    throw std::invalid_argument("discrete Bayes filter: the local occupancy must be square with "
                                "a side of at least 3 px, got size_px " + std::to_string(n));
  }
}

}  // namespace

void DiscreteBayesFilter::measure(const LocalOccupancy& obs) { measure(obs, obs); }

bool DiscreteBayesFilter::along_cols(std::size_t layer) const {
  const Heading h = layer_heading(static_cast<int>(layer));
  return h == Heading::kEast || h == Heading::kWest;
}

void DiscreteBayesFilter::measure(const LocalOccupancy& obs_cols, const LocalOccupancy& obs_rows) {
  check_square(obs_cols);
  check_square(obs_rows);
  if (obs_cols.size_px() != obs_rows.size_px()) {
    throw std::invalid_argument("discrete Bayes filter: the two local occupancies differ in size (" +
                                std::to_string(obs_cols.size_px()) + " and " +
                                std::to_string(obs_rows.size_px()) + " px)");
  }
  if (params_.subcells > 1) {
    measure_subcells(obs_cols, obs_rows);
    return;
  }
  std::array<BlockSums, kMaxLayers> sums_cols{}, sums_rows{};
  block_sums(obs_cols, sums_cols);  // both throw before the belief is touched
  if (&obs_rows != &obs_cols) block_sums(obs_rows, sums_rows);
  double scored_sum = 0.0;  // of the free cells' likelihoods
  for (std::size_t l = 0; l < layer_count(); ++l) {
    BlockErrors err;
    const BlockSums& sums = along_cols(l) || &obs_rows == &obs_cols ? sums_cols[l] : sums_rows[l];
    block_errors(sums, blocks(), err);
    const double pixels = known_pixels(sums, blocks());
    double* lik = likelihood_[l].data();
    double* b = belief_[l].data();
    if (params_.patch_cells == 3) {
      fill_code_table(err, pixels, code_table_[l]);
      const CodeTable& table = code_table_[l];
      for (std::size_t i = 0; i < cell_count(); ++i) lik[i] = table[code_[i]];
    } else {
      fill_row_tables(err);
      const double inv_pixels = pixels > 0.0 ? 1.0 / pixels : 0.0;
      for (std::size_t i = 0; i < cell_count(); ++i) lik[i] = likelihood_of_error_fast(row_table_sse(err, code_[i]), inv_pixels);
    }
    for (std::size_t i = 0; i < cell_count(); ++i) {
      b[i] = flushed(b[i] * lik[i]);
      scored_sum += lik[i] * coarse_free_[i];
    }
  }
  record_uniform_evidence(scored_sum, static_cast<double>(coarse_free_cells_) * layers_);
  normalise_measured(total_mass());
}

// Prefix sums of the known pixels, o and o² over O (as compared: clamped or thresholded, unknown
// left out), (n + 1)² each, so that any
// rectangle's sums cost four lookups.
void DiscreteBayesFilter::integral_images(const LocalOccupancy& obs) {
  const int n = obs.size_px();
  const auto side = static_cast<std::size_t>(n) + 1;
  integral0_.assign(side * side, 0.0);  // no allocation once the capacity is there
  integral1_.assign(side * side, 0.0);
  integral2_.assign(side * side, 0.0);
  const float* data = obs.data().data();
  double raw = 0.0;
  for (int r = 0; r < n; ++r) {
    double row0 = 0.0;
    double row1 = 0.0;
    double row2 = 0.0;
    for (int c = 0; c < n; ++c) {
      const float v = data[static_cast<std::size_t>(r) * n + c];
      raw += v;
      double o = 0.0;
      if (compared(v, params_.binarize, o)) {
        row0 += 1.0;
        row1 += o;
        row2 += o * o;
      }
      const std::size_t at = (static_cast<std::size_t>(r) + 1) * side + c + 1;
      integral0_[at] = integral0_[at - side] + row0;
      integral1_[at] = integral1_[at - side] + row1;
      integral2_[at] = integral2_[at - side] + row2;
    }
  }
  if (!std::isfinite(raw)) {
    throw std::invalid_argument(
        "discrete Bayes filter: the local occupancy has a non-finite pixel");
  }
}

// The sums of O over each block of the (k + 2)² window for one heading and sub-cell shift. Block
// (jr, jc) holds the pixels of the rotated O (map frame, M) whose cell is (jr - 1, jc - 1) of the
// k x k patch: along an axis, pixel i is in cell floor(k (i + d) / n). The M rectangle is mapped
// back to O's frame (the inverse of rotated_block) and summed from the prefix sums.
void DiscreteBayesFilter::subcell_block_sums(int n, Heading h, int shift_r, int shift_c,
                                             BlockSums& out) const {
  const int k = params_.patch_cells, w = window();
  const auto side = static_cast<std::size_t>(n) + 1;
  const auto rect = [&](const std::vector<double>& ii, int r0, int r1, int c0, int c1) {
    const auto at = [&](int r, int c) { return ii[static_cast<std::size_t>(r) * side + static_cast<std::size_t>(c)]; };
    return at(r1, c1) - at(r0, c1) - at(r1, c0) + at(r0, c0);
  };
  const auto span_of = [&](int j, int shift, int& lo, int& hi) {
    lo = std::clamp(first_pixel_of_block(j - 1, n, k) - shift, 0, n);
    hi = std::clamp(first_pixel_of_block(j, n, k) - shift, 0, n);
  };
  for (int jr = 0; jr < w; ++jr) {
    int a0 = 0, a1 = 0;
    span_of(jr, shift_r, a0, a1);
    for (int jc = 0; jc < w; ++jc) {
      int b0 = 0, b1 = 0;
      span_of(jc, shift_c, b0, b1);
      const auto b = static_cast<std::size_t>(w * jr + jc);
      out.s1[b] = out.s2[b] = out.area[b] = 0.0;
      if (a1 <= a0 || b1 <= b0) continue;
      int r0 = a0, r1 = a1, c0 = b0, c1 = b1;  // East: M is O
      switch (h) {
        case Heading::kEast: break;
        case Heading::kNorth: r0 = b0, r1 = b1, c0 = n - a1, c1 = n - a0; break;
        case Heading::kWest: r0 = n - a1, r1 = n - a0, c0 = n - b1, c1 = n - b0; break;
        case Heading::kSouth: r0 = n - b1, r1 = n - b0, c0 = a0, c1 = a1; break;
      }
      out.s1[b] = rect(integral1_, r0, r1, c0, c1);
      out.s2[b] = rect(integral2_, r0, r1, c0, c1);
      out.area[b] = rect(integral0_, r0, r1, c0, c1);
    }
  }
}

void DiscreteBayesFilter::measure_subcells(const LocalOccupancy& obs_cols, const LocalOccupancy& obs_rows) {
  // Both are checked (integral_images throws on a non-finite pixel) before the belief is touched.
  if (&obs_rows != &obs_cols) integral_images(obs_rows);
  integral_images(obs_cols);
  const LocalOccupancy* in_integrals = &obs_cols;
  const int n = obs_cols.size_px(), k = params_.patch_cells, s = params_.subcells, w = window();
  double scored_sum = 0.0;  // of the scored states' likelihoods
  std::size_t scored = 0;
  for (std::size_t l = 0; l < layer_count(); ++l) {
    const LocalOccupancy* obs = along_cols(l) ? &obs_cols : &obs_rows;
    if (obs != in_integrals) {
      integral_images(*obs);
      in_integrals = obs;
    }
    double* lik = likelihood_[l].data();
    for (int qr = 0; qr < s; ++qr) {
      for (int qc = 0; qc < s; ++qc) {
        BlockSums sums;
        subcell_block_sums(n, layer_heading(static_cast<int>(l)), subcell_shift_px(qr, s, n, k),
                           subcell_shift_px(qc, s, n, k), sums);
        BlockErrors err;
        block_errors(sums, w * w, err);
        fill_row_tables(err);
        const double known = known_pixels(sums, w * w);
        const double inv_pixels = known > 0.0 ? 1.0 / known : 0.0;
        for (int r = 0; r < rows_; ++r) {
          const std::size_t row_start = static_cast<std::size_t>(r * s + qr) * fcols_ + qc;
          double* out = lik + row_start;
          const double* prior = belief_[l].data() + row_start;
          const std::uint64_t* codes = code_.data() + static_cast<std::size_t>(r) * cols_;
          const std::uint8_t* free_cell = coarse_free_.data() + static_cast<std::size_t>(r) * cols_;
          for (int c = 0; c < cols_; ++c) {
            // A state with no mass stays at none whatever it scores (occupied cells never hold
            // any; with pruning most states hold none once the belief has narrowed).
            if (!free_cell[c] || prior[c * s] == 0.0) {
              out[c * s] = 0.0;
              continue;
            }
            out[c * s] = likelihood_of_error_fast(row_table_sse(err, codes[c]), inv_pixels);
            scored_sum += out[c * s];
            ++scored;
          }
        }
      }
    }
    double* b = belief_[l].data();
    for (std::size_t i = 0; i < fine_count(); ++i) b[i] = flushed(b[i] * lik[i]);
    std::vector<double>& best = coarse_likelihood_[l];
    std::fill(best.begin(), best.end(), 0.0);
    for (int r = 0; r < frows_; ++r) {
      const double* row = lik + static_cast<std::size_t>(r) * fcols_;
      double* out = best.data() + static_cast<std::size_t>(r / s) * cols_;
      for (int c = 0; c < cols_; ++c)
        for (int i = 0; i < s; ++i) out[c] = std::max(out[c], row[static_cast<std::size_t>(c) * s + i]);
    }
  }
  record_uniform_evidence(scored_sum, static_cast<double>(scored));
  normalise_measured(total_mass());
}

void DiscreteBayesFilter::record_uniform_evidence(double likelihood_sum, double states) {
  log_uniform_evidence_ = likelihood_sum > 0.0 && states > 0.0 && std::isfinite(likelihood_sum)
                              ? std::log(likelihood_sum / states)
                              : -std::numeric_limits<double>::infinity();
}

void DiscreteBayesFilter::normalise_measured(double total) {
  log_evidence_ = total > 0.0 && std::isfinite(total) ? std::log(total) : -std::numeric_limits<double>::infinity();
  if (params_.prune_below_max > 0.0 && total >= std::numeric_limits<double>::min() && std::isfinite(total)) prune();
  normalise(total_mass());
}

// Branch-free: which states fall below is random. The largest state always stays, so some mass is
// left.
void DiscreteBayesFilter::prune() {
  double largest = 0.0;
  for (std::size_t l = 0; l < layer_count(); ++l) largest = std::max(largest, as_array(belief_[l]).maxCoeff());
  const double below = largest * params_.prune_below_max;
  for (std::size_t l = 0; l < layer_count(); ++l) {
    ArrayMap b = as_array(belief_[l]);
    b = (b >= below).select(b, 0.0);
  }
}

// Branch-free, since on a real map which cells can move is unpredictable: moved = p_move *
// can_move * belief leaves every cell and lands offset cells further on. A cell with can_move 1
// has its next cell on the map, so a shifted copy never wraps across a row or off the ends.
void DiscreteBayesFilter::predict_forward(double p_move) {
  check_probability(p_move, "p_move");
  if (params_.subcells > 1) {
    std::fill(move_p_.begin(), move_p_.end(), 0.0);
    move_p_[0] = 1.0 - p_move;
    move_p_[static_cast<std::size_t>(params_.subcells)] = p_move;
    scatter_moves(params_.subcells, [](std::size_t) { return true; });
    normalise(total_mass());
    return;
  }
  const auto n = static_cast<Eigen::Index>(fine_count());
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

void DiscreteBayesFilter::predict_travel(double cells, double sigma_fraction) {
  predict_travel(cells, cells, sigma_fraction);
}

void DiscreteBayesFilter::predict_travel(double cells_along_cols, double cells_along_rows, double sigma_fraction) {
  for (const double cells : {cells_along_cols, cells_along_rows}) {
    if (!(cells >= 0.0 && cells <= kMaxTravelCells)) {
      throw std::invalid_argument("discrete Bayes filter: a forward travel must be in [0, " +
                                  std::to_string(kMaxTravelCells) + "] cells, got " + std::to_string(cells));
    }
  }
  if (!(sigma_fraction >= 0.0) || !std::isfinite(sigma_fraction)) {
    throw std::invalid_argument("discrete Bayes filter: the travel noise must be finite and >= 0, got " +
                                std::to_string(sigma_fraction));
  }
  if (cells_along_cols == cells_along_rows) {
    const int longest = travel_moves(cells_along_cols, sigma_fraction);
    scatter_moves(longest, [](std::size_t) { return true; });
  } else {
    int longest = travel_moves(cells_along_cols, sigma_fraction);
    scatter_moves(longest, [this](std::size_t l) { return along_cols(l); });
    longest = travel_moves(cells_along_rows, sigma_fraction);
    scatter_moves(longest, [this](std::size_t l) { return !along_cols(l); });
  }
  const double total = total_mass();
  log_travel_evidence_ = total > 0.0 && std::isfinite(total) ? std::log(total) : -std::numeric_limits<double>::infinity();
  normalise(total);
}

// Fills move_p_ with P(move m states) for a travel of `cells` cells; returns the longest move.
int DiscreteBayesFilter::travel_moves(double cells, double sigma_fraction) {
  const double x = cells * params_.subcells;  // in states
  const double sigma = sigma_fraction * x;
  const int longest = std::min(kMaxMoveStates, static_cast<int>(std::ceil(x + 4.0 * sigma)) + 1);
  std::fill(move_p_.begin(), move_p_.end(), 0.0);
  if (params_.wall_crossing_penalty < 1.0) {
    // Up to half a cell through a wall is the map's slack (a wall lies anywhere inside its
    // occupied cell), not evidence.
    const double slack = 0.5 * params_.subcells;
    for (int e = 0; e <= longest; ++e)
      wall_penalty_[static_cast<std::size_t>(e)] =
          e <= slack ? 1.0 : std::pow(params_.wall_crossing_penalty, (e - slack) / params_.subcells);
  }
  // A position uniform over the start state, moved by y: it ends in state floor(y) with
  // probability 1 - frac(y) and floor(y) + 1 with frac(y). y is x, or x plus Gaussian noise
  // integrated on a fixed grid of +-4 sigma.
  const auto add = [&](double y, double weight) {
    y = std::clamp(y, 0.0, static_cast<double>(longest));
    const double lo = std::floor(y);
    const double frac = y - lo;
    const auto m = static_cast<std::size_t>(lo);
    move_p_[m] += weight * (1.0 - frac);
    if (frac > 0.0) move_p_[std::min(m + 1, static_cast<std::size_t>(longest))] += weight * frac;
  };
  if (sigma == 0.0) {
    add(x, 1.0);
  } else {
    constexpr int kNodes = 33;
    double total = 0.0;
    for (int j = 0; j < kNodes; ++j) total += std::exp(-0.5 * std::pow(-4.0 + 8.0 * j / (kNodes - 1), 2));
    for (int j = 0; j < kNodes; ++j) {
      const double t = -4.0 + 8.0 * j / (kNodes - 1);
      add(x + sigma * t, std::exp(-0.5 * t * t) / total);
    }
  }
  return longest;
}

// Each state of the chosen layers sends move_p_[m] of its mass m states ahead, or as far as the
// free states go. The caller normalises.
template <typename LayerFilter>
void DiscreteBayesFilter::scatter_moves(int longest, LayerFilter&& chosen) {
  for (std::size_t l = 0; l < layer_count(); ++l) {
    if (!chosen(l)) continue;
    const std::vector<double>& b = belief_[l];
    const std::uint8_t* run = run_[l].data();
    const std::ptrdiff_t offset = step_offset_[l];
    std::fill(scratch_.begin(), scratch_.end(), 0.0);
    const bool penalise = params_.wall_crossing_penalty < 1.0;
    // Only the moves with a probability: a long travel has none of the short ones.
    int m_lo = 0, m_hi = longest;
    while (m_lo < m_hi && move_p_[static_cast<std::size_t>(m_lo)] == 0.0) ++m_lo;
    while (m_hi > m_lo && move_p_[static_cast<std::size_t>(m_hi)] == 0.0) --m_hi;
    for (std::size_t i = 0; i < fine_count(); ++i) {
      const double mass = b[i];
      if (mass == 0.0) continue;
      for (int m = m_lo; m <= m_hi; ++m) {
        const double p = move_p_[static_cast<std::size_t>(m)];
        if (p == 0.0) continue;
        const int moved = std::min<int>(m, run[i]);
        const std::ptrdiff_t to = static_cast<std::ptrdiff_t>(i) + moved * offset;
        // The robot travelled m states; a map wall after `moved` of them says this state (or this
        // scale) is unlikely, by the penalty per cell it would have driven through.
        const double keep = penalise && m > moved ? wall_penalty_[static_cast<std::size_t>(m - moved)] : 1.0;
        scratch_[static_cast<std::size_t>(to)] += keep * p * mass;
      }
    }
    belief_[l].swap(scratch_);
  }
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
  update_marginals();
}

void DiscreteBayesFilter::mix_uniform(double w) {
  check_probability(w, "the uniform mixing weight");
  const double u = w / (static_cast<double>(free_cells_) * layers_);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    std::vector<double>& b = belief_[l];
    // Non-free cells hold 0, so they stay at 0 without a branch.
    for (std::size_t i = 0; i < fine_count(); ++i) b[i] = (1.0 - w) * b[i] + u * free_[i];
  }
  normalise(total_mass());
}

void DiscreteBayesFilter::set_mixture(std::span<const DiscreteBayesFilter* const> parts,
                                      std::span<const double> weights) {
  if (parts.size() != weights.size() || parts.empty()) {
    throw std::invalid_argument("discrete Bayes filter: a mixture needs one weight per part, and a part");
  }
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const DiscreteBayesFilter& p = *parts[i];
    if (p.layers_ != layers_ || p.frows_ != frows_ || p.fcols_ != fcols_ || p.free_cells_ != free_cells_) {
      throw std::invalid_argument("discrete Bayes filter: a mixture's parts must share the map and layers");
    }
    if (!(weights[i] >= 0.0) || !std::isfinite(weights[i])) {
      throw std::invalid_argument("discrete Bayes filter: mixture weights must be finite and >= 0");
    }
  }
  for (std::size_t l = 0; l < layer_count(); ++l) {
    ArrayMap sum = as_array(scratch_);  // then swapped in: this filter may be one of the parts
    sum.setZero();
    for (std::size_t i = 0; i < parts.size(); ++i) {
      if (weights[i] > 0.0) sum += weights[i] * as_array(parts[i]->belief_[l]);
    }
    for (double& v : scratch_) v = flushed(v);
    belief_[l].swap(scratch_);
  }
  normalise(total_mass());
}

void DiscreteBayesFilter::copy_belief_from(const DiscreteBayesFilter& other) {
  if (other.layers_ != layers_ || other.frows_ != frows_ || other.fcols_ != fcols_) {
    throw std::invalid_argument("discrete Bayes filter: copy_belief_from needs the same map and layers");
  }
  for (std::size_t l = 0; l < layer_count(); ++l) {
    std::copy(other.belief_[l].begin(), other.belief_[l].end(), belief_[l].begin());
    if (params_.subcells > 1) std::copy(other.coarse_belief_[l].begin(), other.coarse_belief_[l].end(), coarse_belief_[l].begin());
  }
}

void DiscreteBayesFilter::spread_from(const DiscreteBayesFilter& coarser) {
  if (coarser.layers_ != layers_ || coarser.rows_ != rows_ || coarser.cols_ != cols_ || coarser.params_.subcells != 1) {
    throw std::invalid_argument("discrete Bayes filter: spread_from needs a filter on the same map with one state per cell");
  }
  const int s = params_.subcells;
  const double share = 1.0 / (s * s);
  for (std::size_t l = 0; l < layer_count(); ++l) {
    const std::vector<double>& from = coarser.belief_[l];
    std::vector<double>& to = belief_[l];
    for (int r = 0; r < frows_; ++r)
      for (int c = 0; c < fcols_; ++c)
        to[static_cast<std::size_t>(r) * fcols_ + c] = share * from[static_cast<std::size_t>(r / s) * cols_ + c / s];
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
  update_marginals();
}

const std::vector<double>& DiscreteBayesFilter::coarse_layer(std::size_t l) const {
  return params_.subcells == 1 ? belief_[l] : coarse_belief_[l];
}

Hypothesis DiscreteBayesFilter::best() const {
  Hypothesis out;
  out.p = -1.0;
  for (int l = 0; l < layers_; ++l) {
    const std::vector<double>& b = coarse_layer(static_cast<std::size_t>(l));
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
  const std::size_t k = std::min(out.size(), coarse_free_cells_ * layer_count());
  if (k == 0) return 0;
  std::size_t kept = 0;
  for (int l = 0; l < layers_; ++l) {
    const std::vector<double>& b = coarse_layer(static_cast<std::size_t>(l));
    const Heading heading = layer_heading(l);
    for (std::size_t i = 0; i < cell_count(); ++i) {
      if (coarse_free_[i] == 0) continue;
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
    for (const double p : coarse_layer(l)) {
      if (p > 0.0) h -= p * std::log(p);
    }
  }
  return h;
}

double DiscreteBayesFilter::mass_of(CellIndex c) const {
  if (c.row < 0 || c.row >= rows_ || c.col < 0 || c.col >= cols_) return 0.0;
  const std::size_t i = static_cast<std::size_t>(c.row) * cols_ + c.col;
  double m = 0.0;
  for (std::size_t l = 0; l < layer_count(); ++l) m += coarse_layer(l)[i];
  return m;
}

std::span<const double> DiscreteBayesFilter::belief(int layer) const {
  check_layer(layer);
  return coarse_layer(static_cast<std::size_t>(layer));
}

std::span<const double> DiscreteBayesFilter::likelihood(int layer) const {
  check_layer(layer);
  const auto l = static_cast<std::size_t>(layer);
  return params_.subcells == 1 ? likelihood_[l] : coarse_likelihood_[l];
}

std::span<const double> DiscreteBayesFilter::fine_belief(int layer) const {
  check_layer(layer);
  return belief_[static_cast<std::size_t>(layer)];
}

std::span<const double> DiscreteBayesFilter::fine_likelihood(int layer) const {
  check_layer(layer);
  return likelihood_[static_cast<std::size_t>(layer)];
}

}  // namespace cmn
