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
// With `binarize`, O is thresholded at 0.5 first. Computed from per-block sums of O so each (cell,
// layer) costs O(1) for k = 3 (a lookup by the 9-bit neighbourhood code) and O(k^2) otherwise;
// equal to the pixel-by-pixel
// definition to 1e-9 (tests keep the naive reference).
//
// Prediction: a forward move splits each layer's mass between staying (1 - p_move) and moving one
// cell along the layer's heading (p_move); mass whose next cell is occupied stays; occupied cells
// hold nothing. A pivot rotates the layers. Callers measure, then predict (the thesis applies each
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
  int rows() const;
  int cols() const;
  // The heading of layer index l (0..layers()-1).
  Heading layer_heading(int l) const;

  void reset_uniform();
  // Multiplies by the likelihood of `obs` and normalises. O must be square with a side that is at
  // least 3 px (its data() holding size_px² values) and every pixel finite; throws
  // std::invalid_argument otherwise, leaving the belief unchanged. Pixels are clamped to [0, 1]
  // first; with `binarize`, a pixel >= 0.5 counts as free (1), anything else as occupied (0).
  void measure(const LocalOccupancy& obs);
  // One forward action with probability p_move of having crossed into the next cell, in [0, 1];
  // throws std::invalid_argument otherwise.
  void predict_forward(double p_move);
  // A 90° pivot: turning left, the mass of layer h moves to layer turned_left(h). No effect with a
  // known heading (the caller owns the heading then).
  void predict_turn(Turn turn);
  // belief = (1 - w) belief + w uniform: a robot carried elsewhere can recover. w in [0, 1];
  // throws std::invalid_argument otherwise.
  void mix_uniform(double w);

  // The most probable (heading, cell); ties go to the lowest (layer, row, col).
  Hypothesis best() const;
  // The k most probable states (heading, free cell), in decreasing order (ties as in best());
  // writes min(k, layers() * free cells) entries and returns how many.
  std::size_t top_k(std::span<Hypothesis> out) const;
  double entropy() const;  // nats
  double mass_of(CellIndex c) const;  // summed over layers; 0 off the map

  // Layer l's belief, rows*cols row-major; and the likelihood of the last measurement (all ones
  // before the first), for every cell including occupied ones. Throw std::out_of_range for a bad l.
  std::span<const double> belief(int layer) const;
  std::span<const double> likelihood(int layer) const;

 private:
  static constexpr int kMaxLayers = 4;
  static constexpr int kMaxBlocks = 49;         // up to a 7x7 neighbourhood, block b = k * row + col
  static constexpr int kPatchCodes = 1 << 9;    // 3x3 patch codes: bit b set = block b free

  // Per rotation of O, the sums over each of its k x k blocks.
  struct BlockSums {
    std::array<double, kMaxBlocks> s1{};    // sum of o
    std::array<double, kMaxBlocks> s2{};    // sum of o²
    std::array<double, kMaxBlocks> area{};  // pixel count
  };
  struct BlockErrors {
    double base = 0.0;                                     // every block occupied
    std::array<double, kMaxBlocks> free_minus_occupied{};  // change when block b is free
  };
  using CodeTable = std::array<double, kPatchCodes>;
  int blocks() const { return params_.patch_cells * params_.patch_cells; }

  std::size_t cell_count() const { return static_cast<std::size_t>(rows_) * cols_; }
  std::size_t layer_count() const { return static_cast<std::size_t>(layers_); }
  void check_layer(int layer) const;
  void build_codes_and_moves(const CoarseMap& map);
  void block_sums(const LocalOccupancy& obs, std::array<BlockSums, kMaxLayers>& sums) const;
  void block_errors(const BlockSums& sums, BlockErrors& out) const;
  double likelihood_of_error(double sse, double pixels) const;
  void fill_code_table(const BlockErrors& err, double pixels, CodeTable& table) const;
  double wide_patch_likelihood(const BlockErrors& err, std::uint64_t code, double pixels) const;
  // Scales the belief to total 1 (`total` is its current sum); resets to uniform if the total
  // itself has underflowed (or is not finite). measure() flushes tiny values to 0 beforehand.
  void normalise(double total);
  double total_mass() const;

  DbfParams params_;
  int layers_ = 0;
  int rows_ = 0;
  int cols_ = 0;
  Heading known_ = Heading::kEast;
  std::size_t free_cells_ = 0;
  std::vector<std::uint8_t> free_;               // per cell: 1 if free
  std::vector<std::uint64_t> code_;              // per cell: k*k-bit neighbourhood code
  // Per layer and cell: 1 if the cell and the next one along the layer's heading are free, else
  // 0. Doubles, so that the forward move is branch-free array arithmetic.
  std::array<std::vector<double>, kMaxLayers> can_move_;
  std::array<std::ptrdiff_t, kMaxLayers> step_offset_{};     // per layer: index change of a step
  std::array<std::vector<double>, kMaxLayers> belief_;       // per layer, row-major
  std::array<std::vector<double>, kMaxLayers> likelihood_;   // per layer, last measurement
  std::vector<double> scratch_;                  // one layer: the mass that moves
  std::array<CodeTable, kMaxLayers> code_table_{};  // per layer: likelihood of each patch code
};

}  // namespace cmn
