#pragma once
// The map's scale as part of the state (issue 11; docs/accuracy.md §2 shows why: a discrete Bayes
// filter that assumes a cell size 17% off the truth ends confidently wrong in half the trials).
//
// A bank of discrete Bayes filters over the same cells, one per scale hypothesis s_k = (sx, sy),
// metres per cell along the map's columns and rows, with a weight pi_k: the joint belief is
// p(state, s_k) = pi_k b_k(state), Rao-Blackwellised over the scale
// (../shared/research/scale_and_sketch_anchors.md §6.2, §7 Design 1).
//   - Measure: layer k draws the scan into its own local grid spanning the patch at its scale (the
//     grid's pixel count fixed, its metres per pixel proportional to s_k; with sx != sy the scan is
//     drawn once per axis pair), measures its filter, and pi_k *= E_k^beta, where E_k is the sum
//     over states of prior x likelihood (DiscreteBayesFilter::last_log_evidence). beta < 1 undoes
//     part of the likelihood's sharpening (gamma), so that one scan does not lock a scale in.
//   - Predict: a forward travel of d metres moves layer k's E/W layers d / sx cells and its N/S
//     layers d / sy cells; then the joint mass drifts between neighbouring scales by
//     rho = min(0.25, d * drift_per_m) (a sketch's proportions change along the way, and a
//     hypothesis pruned too early comes back).
//   - Layers whose weight falls below prune_below are not updated (weight 0) until drift feeds
//     them again or the bank is reset: after convergence only the best scale and its neighbours
//     cost anything.
//   - The cell marginal sum_k pi_k b_k (marginal()) is what the planner and the arrival test see.
// With one scale (min = max) it is exactly one DiscreteBayesFilter at that cell size.
//
// Layouts: isotropic layers log-spaced by `ratio` from min to max (sx = sy), or, with per_axis, a
// log grid over sx and sy each with `ratio` steps and |log(sx/sy)| <= log(1 + max_aspect).
//
// Pure value type: no I/O, no clocks, no threads; not thread-safe. measure / predict allocate
// nothing once the first scan of a given beam count has been seen.

#include <array>
#include <cstddef>
#include <vector>

#include "estimators/coarse_map.hpp"
#include "estimators/discrete_bayes_filter.hpp"
#include "estimators/local_occupancy.hpp"
#include "estimators/observation.hpp"
#include "estimators/scan.hpp"
#include "estimators/scan_occupancy.hpp"

namespace cmn {

struct ScaleBankParams {
  // Range of metres per cell the bank considers; min == max: the scale is known (one layer).
  double min_m_per_cell = kUnsetScale;
  double max_m_per_cell = kUnsetScale;
  // Ratio between neighbouring layers, > 1. The filter tolerates about 7% of scale error
  // (docs/accuracy.md §2), so a layer at most sqrt(1.15) off the truth is close enough.
  double ratio = 1.15;
  // Separate scales along the map's columns and rows (a sketch stretched one way).
  bool per_axis = false;
  double max_aspect = 0.3;  // per_axis: |sx / sy - 1| up to about this
  double evidence_exponent = 0.5;        // beta, in (0, 1]
  double drift_per_m = 0.01;             // share of the mass that moves to each neighbour per metre
  double prune_below = 1e-3;             // weights below this are set to 0 and skipped
  // DbfParams::wall_crossing_penalty for every layer when there is more than one (a single known
  // scale keeps the filter's own setting), in (0, 1].
  double wall_crossing_penalty = 0.2;
  // While the scale is open (more than one layer), the layers keep one state per cell even when
  // the filter asks for sub-cells, until the weighted spread of log scale falls to
  // search_until_log_spread; then every layer moves to sub-cells. A reset starts the search again.
  bool search_without_subcells = true;
  double search_until_log_spread = 0.1;
  // A prior centred on this scale (log-normal, sigma prior_log_sigma), or flat in log when unset.
  double prior_m_per_cell = kUnsetScale;
  double prior_log_sigma = 0.35;  // about x1.4 per sigma: a hint that may be off by 2x is 2 sigma

  static constexpr double kUnsetScale = 0.0;
};

struct ScaleEstimate {
  double x_m_per_cell = 0.0;  // along the map's columns (E/W)
  double y_m_per_cell = 0.0;  // along its rows (N/S)
  // Weighted standard deviation of log s per axis: exp(spread) - 1 is the relative spread.
  double x_log_spread = 0.0;
  double y_log_spread = 0.0;
  double along(Heading h) const {
    return h == Heading::kEast || h == Heading::kWest ? x_m_per_cell : y_m_per_cell;
  }
};

class ScaleBank {
 public:
  // `grid` is the local grid at scale `grid_scale_m_per_cell` (its metres per pixel scale with
  // each layer's cell size; its pixel count is kept). Throws std::invalid_argument for bad params
  // (min <= 0, min > max, ratio <= 1, beta outside (0, 1], a negative drift, a prune threshold
  // outside [0, 0.1), or more than kMaxLayers layers), or what the filter throws.
  ScaleBank(const CoarseMap& map, const DbfParams& filter, const ScaleBankParams& params,
            const LocalOccupancyParams& grid, double grid_scale_m_per_cell, const ObservationDrawParams& draw);

  static constexpr int kMaxLayers = 64;

  int layers() const { return static_cast<int>(layers_.size()); }
  int active_layers() const;
  bool searching() const { return searching_; }  // ScaleBankParams::search_without_subcells
  double weight(int k) const { return layers_.at(static_cast<std::size_t>(k)).weight; }
  double layer_x_m_per_cell(int k) const { return layers_.at(static_cast<std::size_t>(k)).sx; }
  double layer_y_m_per_cell(int k) const { return layers_.at(static_cast<std::size_t>(k)).sy; }
  const DiscreteBayesFilter& layer(int k) const { return layers_.at(static_cast<std::size_t>(k)).filter; }

  // Uniform beliefs, the prior's weights, every layer active.
  void reset();
  // Any scan is accepted: returns that are not finite or outside the scan's range are left out of
  // the drawing (scan_to_local_occupancy), so each layer's grid holds only 0 and 1 and its filter
  // never refuses it.
  void measure(const Scan& scan);
  // The same for any observation (estimators/observation.hpp): a depth panorama's grid holds
  // unknown too, which the filters leave out. Throws std::invalid_argument for a bad depth view
  // (the first layer's drawing does, before any belief has changed).
  void measure(const Observation& obs);
  // log of the last measure()'s evidence with the scale summed out: log sum over layers of weight
  // x exp(the layer's last_log_evidence), the weights as they were before it; the average
  // likelihood of the scan under the belief. 0 before the first measurement, -inf if every layer
  // underflowed.
  double last_log_evidence() const { return log_evidence_; }
  // The same with each layer's uniform evidence (DiscreteBayesFilter::last_log_uniform_evidence).
  double last_log_uniform_evidence() const { return log_uniform_evidence_; }
  // A forward travel of `metres` (>= 0) by odometry with the relative sigma of the filter's
  // predict_travel. Throws std::invalid_argument for a negative or non-finite distance.
  void predict_travel(double metres, double sigma_fraction);
  void predict_turn(Turn turn);
  void mix_uniform(double w);

  // The belief over states with the scale summed out. Valid until the next non-const call.
  const DiscreteBayesFilter& marginal() const;
  ScaleEstimate estimate() const;

 private:
  struct Layer {
    double sx = 0.0, sy = 0.0;
    double weight = 0.0;
    double prior = 0.0;
    DiscreteBayesFilter filter;
    // The scan drawn for this scale, facing along the columns (E/W) and the rows (N/S; only when
    // sx != sy): sized once, at this layer's metres per pixel.
    LocalOccupancy grid_cols{}, grid_rows{};
  };
  void build_layers(const CoarseMap& map, const DbfParams& filter);
  void end_search();
  bool search_settled() const;
  void draw(const Observation& obs, double forward_scale, double side_scale, LocalOccupancy& out);
  void drift(double rho);
  void drift_chain(const std::vector<int>& chain, double rho);
  void normalise_weights();

  ScaleBankParams params_;
  CoarseMap map_;
  DbfParams fine_params_;   // the layers' filter once the search is over
  bool searching_ = false;  // layers hold one state per cell (search_without_subcells)
  LocalOccupancyParams grid_;
  double grid_scale_m_per_cell_;
  ObservationDrawer drawer_;
  std::vector<Layer> layers_;
  std::vector<std::vector<int>> chains_;  // neighbouring scales, in order, for the drift
  std::vector<double> old_weight_;
  double undrifted_m_ = 0.0;  // travel since the last drift
  double log_evidence_ = 0.0;
  double log_uniform_evidence_ = 0.0;
  static constexpr double kDriftBatch = 0.02;  // drift once rho reaches this (2 m at the default)
  // Scratch for drift: the previous layer's belief before it was mixed, and the current one's.
  std::vector<DiscreteBayesFilter> drift_scratch_;
  mutable std::vector<DiscreteBayesFilter> marginal_;  // one, or none with a single layer
  mutable bool marginal_stale_ = true;
  mutable std::vector<const DiscreteBayesFilter*> parts_;
  mutable std::vector<double> part_weights_;
};

}  // namespace cmn
