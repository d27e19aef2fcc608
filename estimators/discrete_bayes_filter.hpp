#pragma once
// The discrete Bayes filter of CMN (seed §2.2, §3.1): belief over (heading layer, row, col) of a
// coarse map, uniform over free cells at start, with four heading layers E, N, W, S (or one layer
// when the heading is known).
//
// Measurement: for each cell c and layer h, the local occupancy O (robot-centred, facing east,
// 1 free) rotated so that the robot's forward points along h, is compared with the k x k
// neighbourhood of c (k = patch_cells, 3 in the thesis) scaled up to O's size by nearest-neighbour
// blocks (pixel i of N belongs to block floor(k i / N); cells outside the map count as occupied),
// by mean squared error:
//   L(c, h) = max(floor, (1 - MSE)^gamma),
// where, for a block whose map cell is occupied, its squared error (the count of O's free
// pixels in it, or their sum of squares when soft) is replaced by
//   area * max(0, 1 - occupied_fraction / occupied_saturation),  occupied_fraction = 1 - sum o² / area
// (occupied_saturation 1 gives exactly the plain MSE).
// Unknown pixels (exactly kOccupancyUnknown: a depth camera's blind side) are left out: the
// squared errors, each block's area and the MSE's pixel count are over the known pixels only, so
// what no sensor saw counts neither as free nor as occupied. An O with no known pixel scores every
// state 1. With `binarize`, the known pixels are thresholded at 0.5 first. Computed from per-block sums of O so each (cell,
// layer) costs O(1) for k = 3 (a lookup by the 9-bit neighbourhood code) and O(k^2) otherwise;
// equal to the pixel-by-pixel
// definition to 1e-9 (tests keep the naive reference).
//
// Sub-cells (`subcells` s > 1): the robot can stand anywhere inside a cell, and a patch centred
// on the cell then fits the true cell poorly. The filter then tracks the position to 1/s of a
// cell: each cell holds s x s sub-cell states, and sub-cell (qr, qc) compares O with the map
// shifted by d = round(((q + 0.5) / s - 0.5) n / k) pixels per axis (pixel i of the rotated O lies
// in the cell floor(k (i + d) / n) of the patch, which may be one past either edge: the block
// decomposition runs over a (k + 2) x (k + 2) neighbourhood). Saturation and gamma as above, per
// block = per map cell. Forward moves are then counted in sub-cells (predict_travel), so the
// sub-cell position follows odometry from step to step. belief(), best(), top_k(), entropy() and
// mass_of() report the cell marginal (sum over the cell's sub-cells); fine_belief() has the states.
//
// Prediction: a forward move splits each layer's mass between staying (1 - p_move) and moving one
// cell along the layer's heading (p_move); mass whose next cell is occupied stays; occupied cells
// hold nothing. predict_travel(cells) generalises it to an odometry distance: the number of
// (sub-)cells crossed is that of a uniform position inside the start state plus the distance with
// Gaussian noise, and mass stops at the last free state before an occupied one. A pivot rotates
// the layers. Callers measure, then predict (the thesis applies each
// measurement one step late and drops it on pivots: study §7 items 1, 4–6).
//
// Pure value type: no I/O, no clocks; every buffer is sized in the constructor, so measure,
// predict_*, mix_uniform, best and top_k never allocate (tests count operator new). Not
// thread-safe: one owner calls everything. Spans returned by belief() / likelihood() stay valid
// until the next non-const call.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "estimators/coarse_map.hpp"
#include "estimators/local_occupancy.hpp"

namespace cmn {

enum class Turn : std::uint8_t { kLeft, kRight };

struct DbfParams {
  double gamma = 2.0;              // likelihood exponent (thesis 1, Xu's RAL code 2), > 0
  double likelihood_floor = 1e-6;  // lower bound of a likelihood, in (0, 1)
  bool binarize = true;            // threshold O at 0.5 before comparing
  // An occupied map cell is fully matched once this fraction of its block of O is occupied, in
  // (0, 1]; 1 is the thesis's plain MSE. A LiDAR marks occupied only from a wall outwards, and a
  // coarse cell is occupied when a wall crosses any part of it, so a true occupied neighbour
  // typically shows 20-40% occupied in O: under plain MSE that costs the true cell more than an
  // open cell elsewhere costs. Measured on aws_small_house at 0.4 m cells (scan from random
  // poses): the true state's rank among all states at the 90th percentile fell from 0.67 (plain
  // MSE) to 0.04 at 0.1.
  double occupied_saturation = 0.1;
  // Side of the neighbourhood compared with O, in cells: 3 (the thesis), 5 or 7. O is taken to
  // span that many cells. A wider patch sees more structure per scan (fewer open-space states
  // tie with the true one) at O(k^2) instead of O(1) per (cell, layer).
  int patch_cells = 3;
  bool known_heading = false;      // one layer only: the heading is known
  // Sub-cell states per cell and axis, 1..4 (1: the thesis's one state per cell). More than 1
  // needs patch_cells <= 5.
  int subcells = 1;
  // A forward travel that the map's walls would have stopped short: the mass is kept at the last
  // free state, as always, but scaled by this per cell it would have driven through beyond half a
  // cell, in (0, 1]; 1 (off) is the thesis's rule. The robot did drive that far, so the state, or
  // the scale that put a wall there, is unlikely: the strongest scale cue a map gives
  // (../shared/research/scale_and_sketch_anchors.md §6.6). The mass lost is reported by
  // last_log_travel_evidence().
  double wall_crossing_penalty = 1.0;
  // After each measurement, a state whose mass is below this fraction of the largest state's is
  // set to 0, in [0, 1e-3]; 0 (off) keeps them all. A state with no mass is not scored by the
  // sub-cell measurement and skipped by the forward move, so once the belief has narrowed an
  // iteration costs little. The price: a state pruned is gone until something puts mass back
  // (mix_uniform, reset_uniform, a mixture). 1e-12 is some two measurements at the likelihood
  // floor behind the best state.
  double prune_below_max = 0.0;
};

struct Hypothesis {
  Heading heading = Heading::kEast;
  CellIndex cell;
  double p = 0.0;
};

class DiscreteBayesFilter {
 public:
  // The map's unknown cells are treated as occupied. `known` is the heading of the single layer
  // when params.known_heading. Throws std::invalid_argument for bad params or a map with no
  // free cell.
  DiscreteBayesFilter(const CoarseMap& map, const DbfParams& params,
                      Heading known = Heading::kEast);

  int layers() const;
  int rows() const;  // of the coarse map
  int cols() const;
  int subcells() const { return params_.subcells; }
  // The heading of layer index l (0..layers()-1).
  Heading layer_heading(int l) const;

  void reset_uniform();
  // Multiplies by the likelihood of `obs` and normalises. O must be square with a side that is at
  // least 3 px (its data() holding size_px² values) and every pixel finite; throws
  // std::invalid_argument otherwise, leaving the belief unchanged. Pixels are clamped to [0, 1]
  // first; with `binarize`, a pixel >= 0.5 counts as free (1), anything else as occupied (0). A
  // pixel equal to kOccupancyUnknown is not compared (see the top of this file).
  void measure(const LocalOccupancy& obs);
  // The same with a different O for the layers facing along the map's columns (E, W) and along
  // its rows (N, S): a map whose cells are not square in metres needs the scan drawn at a
  // different scale per axis. Both must have the same size; both are checked first.
  void measure(const LocalOccupancy& obs_cols, const LocalOccupancy& obs_rows);
  // log of the sum over states of prior x likelihood of the last measure(): the evidence a scale
  // bank weighs hypotheses by (-inf if the belief underflowed; 0 before the first measurement).
  double last_log_evidence() const { return log_evidence_; }
  // log of the last measure()'s likelihood averaged over the free states it scored (those that
  // held mass, or every free cell with the 3 x 3 patch and one state per cell): the evidence a
  // uniform belief would have had, how well the scan fits "anywhere". Evidence well below it says
  // the belief sits where the scan fits worse than a random place: the truth has been lost
  // (NavigatorParams::collapse_log_ratio). 0 before the first measurement, -inf if nothing scored.
  double last_log_uniform_evidence() const { return log_uniform_evidence_; }
  // log of the mass left after the last predict_travel's wall-crossing penalty (0 without one).
  double last_log_travel_evidence() const { return log_travel_evidence_; }
  // One forward action with probability p_move of having crossed into the next cell, in [0, 1];
  // throws std::invalid_argument otherwise.
  void predict_forward(double p_move);
  // A forward action that travelled `cells` cells by odometry (>= 0, at most kMaxTravelCells),
  // with a Gaussian error of sigma_fraction * cells (>= 0). Throws std::invalid_argument
  // otherwise. With subcells 1 and sigma 0 it equals predict_forward(min(cells, 1)) up to
  // cells = 1 and moves some mass two cells beyond.
  void predict_travel(double cells, double sigma_fraction);
  // The same with a different number of cells for the layers facing along the columns (E, W) and
  // the rows (N, S).
  void predict_travel(double cells_along_cols, double cells_along_rows, double sigma_fraction);
  static constexpr double kMaxTravelCells = 8.0;
  // A 90° pivot: turning left, the mass of layer h moves to layer turned_left(h). No effect with a
  // known heading (the caller owns the heading then).
  void predict_turn(Turn turn);
  // belief = (1 - w) belief + w uniform: a robot carried elsewhere can recover. w in [0, 1];
  // throws std::invalid_argument otherwise.
  void mix_uniform(double w);
  // belief = normalised sum of weights[i] x parts[i]'s belief, over the fine states: a scale
  // bank's marginal, or the drift of mass between its layers. The parts must have been built on
  // the same map with the same params (throws std::invalid_argument otherwise, or for a negative
  // or non-finite weight). This filter may be one of the parts.
  void set_mixture(std::span<const DiscreteBayesFilter* const> parts, std::span<const double> weights);
  // The belief (not the likelihood) of a filter built on the same map with the same layers and
  // sub-cells; throws std::invalid_argument otherwise. Allocation-free.
  void copy_belief_from(const DiscreteBayesFilter& other);
  // The belief of a filter on the same map with one state per cell, each cell's mass shared
  // equally among its sub-cells. Throws std::invalid_argument otherwise.
  void spread_from(const DiscreteBayesFilter& coarser);

  // The most probable (heading, cell); ties go to the lowest (layer, row, col).
  Hypothesis best() const;
  // The k most probable states (heading, free cell), in decreasing order (ties as in best());
  // writes min(k, layers() * free cells) entries and returns how many.
  std::size_t top_k(std::span<Hypothesis> out) const;
  double entropy() const;  // nats
  double mass_of(CellIndex c) const;  // summed over layers; 0 off the map

  // Layer l's belief, rows*cols row-major; and the likelihood of the last measurement (all ones
  // before the first; with sub-cells, the best of the cell's sub-cells). The states that held no
  // mass before it (an occupied cell's, any flushed or pruned) are not scored and read 0: their
  // mass stays 0 whatever they score, and skipping them halves the measurement on a typical
  // building map. The exception is the 3 x 3 patch with one state per cell, which scores every
  // cell, occupied ones included (a table lookup costs less than the test).
  // Throw std::out_of_range for a bad l.
  std::span<const double> belief(int layer) const;
  std::span<const double> likelihood(int layer) const;
  // The same over the sub-cell states: (rows*s) x (cols*s) row-major, sub-cell (qr, qc) of cell
  // (r, c) at row r*s + qr, column c*s + qc. Equal to belief()/likelihood() when s = 1.
  std::span<const double> fine_belief(int layer) const;
  std::span<const double> fine_likelihood(int layer) const;

 private:
  static constexpr int kMaxLayers = 4;
  static constexpr int kMaxBlocks = 49;         // up to a 7x7 neighbourhood, block b = w * row + col
  static constexpr int kMaxMoveStates = 255;    // longest move in fine states of one action
  static constexpr int kPatchCodes = 1 << 9;    // 3x3 patch codes: bit b set = block b free
  static constexpr std::size_t kRowCodes = 1 << 7;  // codes of one row of a window up to 7 wide

  // Per rotation of O, the sums over each of its k x k blocks.
  struct BlockSums {
    std::array<double, kMaxBlocks> s1{};    // sum of o
    std::array<double, kMaxBlocks> s2{};    // sum of o²
    std::array<double, kMaxBlocks> area{};  // count of known pixels (not kOccupancyUnknown)
  };
  struct BlockErrors {
    double base = 0.0;                                     // every block occupied
    std::array<double, kMaxBlocks> free_minus_occupied{};  // change when block b is free
  };
  using CodeTable = std::array<double, kPatchCodes>;
  int blocks() const { return params_.patch_cells * params_.patch_cells; }
  // Side of the neighbourhood a sub-cell's comparison can reach: k, or k + 2 with sub-cells.
  int window() const { return params_.subcells > 1 ? params_.patch_cells + 2 : params_.patch_cells; }

  std::size_t cell_count() const { return static_cast<std::size_t>(rows_) * cols_; }
  std::size_t fine_count() const { return static_cast<std::size_t>(frows_) * fcols_; }
  std::size_t layer_count() const { return static_cast<std::size_t>(layers_); }
  void check_layer(int layer) const;
  void build_codes_and_moves(const CoarseMap& map);
  bool along_cols(std::size_t layer) const;  // layer faces E or W
  void block_sums(const LocalOccupancy& obs, std::array<BlockSums, kMaxLayers>& sums) const;
  void block_errors(const BlockSums& sums, int count, BlockErrors& out) const;
  void measure_subcells(const LocalOccupancy& obs_cols, const LocalOccupancy& obs_rows);
  void normalise_measured(double total);  // records the evidence, prunes, then normalises
  void record_uniform_evidence(double likelihood_sum, double states);
  void prune();
  int travel_moves(double cells, double sigma_fraction);
  void integral_images(const LocalOccupancy& obs);
  void subcell_block_sums(int n, Heading h, int shift_r, int shift_c, BlockSums& out) const;
  void update_marginals();
  template <typename LayerFilter>
  void scatter_moves(int longest, LayerFilter&& chosen);
  const std::vector<double>& coarse_layer(std::size_t l) const;
  double likelihood_of_error(double sse, double pixels) const;
  static double known_pixels(const BlockSums& sums, int count);
  // The same with 1 / pixels given (0: nothing known), inlined for the sub-cell measurement's
  // per-state loop.
  double likelihood_of_error_fast(double sse, double inv_pixels) const {
    if (inv_pixels == 0.0) return 1.0;
    double agreement = 1.0 - sse * inv_pixels;
    agreement = agreement < 0.0 ? 0.0 : (agreement > 1.0 ? 1.0 : agreement);
    if (integer_gamma_ == 0) return likelihood_of_error(sse, 1.0 / inv_pixels);
    double result = 1.0, base = agreement;
    for (int e = integer_gamma_; e > 0; e >>= 1) {
      if (e & 1) result *= base;
      base *= base;
    }
    return result > params_.likelihood_floor ? result : params_.likelihood_floor;
  }
  void fill_code_table(const BlockErrors& err, double pixels, CodeTable& table) const;
  void fill_row_tables(const BlockErrors& err);
  // The squared error of a window()²-bit neighbourhood code, from the tables fill_row_tables made.
  double row_table_sse(const BlockErrors& err, std::uint64_t code) const {
    const int w = window();
    const std::uint64_t row_mask = (std::uint64_t{1} << w) - 1;
    double sse = err.base;
    for (int jr = 0; jr < w; ++jr)
      sse += row_table_[static_cast<std::size_t>(jr) * kRowCodes + ((code >> (jr * w)) & row_mask)];
    return sse;
  }
  // Scales the belief to total 1 (`total` is its current sum); resets to uniform if the total
  // itself has underflowed (or is not finite). measure() flushes tiny values to 0 beforehand.
  void normalise(double total);
  double total_mass() const;

  DbfParams params_;
  int layers_ = 0;
  int rows_ = 0;
  int cols_ = 0;
  double log_evidence_ = 0.0;
  double log_travel_evidence_ = 0.0;
  double log_uniform_evidence_ = 0.0;
  int integer_gamma_ = 0;  // gamma when it is a whole number up to 64 (computed by squaring), else 0
  int frows_ = 0;  // fine states: rows_ * subcells
  int fcols_ = 0;
  Heading known_ = Heading::kEast;
  std::size_t free_cells_ = 0;                   // fine states that are free
  std::size_t coarse_free_cells_ = 0;
  std::vector<std::uint8_t> free_;               // per fine state: 1 if its cell is free
  std::vector<std::uint8_t> coarse_free_;        // per cell
  std::vector<std::uint64_t> code_;              // per cell: window()²-bit neighbourhood code
  // Per layer and fine state: 1 if the state and the next one along the layer's heading are free,
  // else 0. Doubles, so that the forward move is branch-free array arithmetic.
  std::array<std::vector<double>, kMaxLayers> can_move_;
  // Per layer and fine state: how many free states follow along the heading (capped).
  std::array<std::vector<std::uint8_t>, kMaxLayers> run_;
  std::array<std::ptrdiff_t, kMaxLayers> step_offset_{};     // per layer: index change of a step
  std::array<std::vector<double>, kMaxLayers> belief_;       // per layer, fine, row-major
  std::array<std::vector<double>, kMaxLayers> likelihood_;   // per layer, fine, last measurement
  // With sub-cells: the cell marginals of belief_ and the best sub-cell likelihood per cell.
  std::array<std::vector<double>, kMaxLayers> coarse_belief_;
  std::array<std::vector<double>, kMaxLayers> coarse_likelihood_;
  std::vector<double> scratch_;                  // one layer: the mass that moves
  std::array<CodeTable, kMaxLayers> code_table_{};  // per layer: likelihood of each patch code
  std::vector<double> integral0_, integral1_, integral2_;  // (n + 1)² prefix sums of known, o, o²; sub-cells only
  std::array<double, kMaxMoveStates + 1> move_p_{};  // predict_travel: P(move m states)
  std::array<double, kMaxMoveStates + 1> wall_penalty_{};  // per state driven through a wall
  std::array<double, 7 * kRowCodes> row_table_{};    // wide patches: per window row and row code
};

}  // namespace cmn
