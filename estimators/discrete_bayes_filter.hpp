#pragma once
// The discrete Bayes filter of CMN (seed §2.2, §3.1): belief over (heading layer, row, col) of a
// coarse map, uniform over free cells at start, with four heading layers E, N, W, S (or one layer
// when the heading is known).
//
// Measurement: for each cell c and layer h, the local occupancy O (robot-centred, facing east,
// 1 free) rotated so that the robot's forward points along h, is compared with the 3x3
// neighbourhood of c scaled up to O's size by nearest-neighbour blocks (pixel i of N belongs to
// block floor(3 i / N); cells outside the map count as occupied), by mean squared error:
//   L(c, h) = max(floor, (1 - MSE)^gamma).
// With `binarize`, O is thresholded at 0.5 first. Computed from per-block sums of O so each (cell,
// layer) costs O(1) (a lookup by the 9-bit neighbourhood code); equal to the pixel-by-pixel
// definition to 1e-9 (tests keep the naive reference).
//
// Prediction: a forward move splits each layer's mass between staying (1 - p_move) and moving one
// cell along the layer's heading (p_move); mass whose next cell is occupied stays; occupied cells
// hold nothing. A pivot rotates the layers. Callers measure, then predict (the thesis applies each
// measurement one step late and drops it on pivots: study §7 items 1, 4–6).
//
// Pure value type: no I/O, no clocks; no heap allocation after construction.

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
  // least 3 px; throws std::invalid_argument otherwise.
  void measure(const LocalOccupancy& obs);
  void predict_forward(double p_move);
  void predict_turn(Turn turn);
  // belief = (1 - w) belief + w uniform: a robot carried elsewhere can recover.
  void mix_uniform(double w);

  // The most probable (heading, cell); ties go to the lowest (layer, row, col).
  Hypothesis best() const;
  // The k most probable, in decreasing order (ties as in best()); writes min(k, states) entries
  // and returns how many.
  std::size_t top_k(std::span<Hypothesis> out) const;
  double entropy() const;  // nats
  double mass_of(CellIndex c) const;  // summed over layers

  // Layer l's belief, rows*cols row-major; and the likelihood of the last measurement.
  std::span<const double> belief(int layer) const;
  std::span<const double> likelihood(int layer) const;
};

}  // namespace cmn
