#include "estimators/scale_bank.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cmn {
namespace {

void validate(const ScaleBankParams& p) {
  const auto fail = [](const std::string& why) { throw std::invalid_argument("scale bank: " + why); };
  if (!(p.min_m_per_cell > 0.0) || !std::isfinite(p.min_m_per_cell))
    fail("min_m_per_cell must be finite and > 0, got " + std::to_string(p.min_m_per_cell));
  if (!(p.max_m_per_cell >= p.min_m_per_cell) || !std::isfinite(p.max_m_per_cell))
    fail("max_m_per_cell must be finite and >= min_m_per_cell, got " + std::to_string(p.max_m_per_cell));
  if (!(p.ratio > 1.0) || !std::isfinite(p.ratio)) fail("ratio must be > 1, got " + std::to_string(p.ratio));
  if (!(p.max_aspect >= 0.0 && p.max_aspect < 1.0)) fail("max_aspect must be in [0, 1), got " + std::to_string(p.max_aspect));
  if (!(p.evidence_exponent > 0.0 && p.evidence_exponent <= 1.0))
    fail("evidence_exponent must be in (0, 1], got " + std::to_string(p.evidence_exponent));
  if (!(p.drift_per_m >= 0.0) || !std::isfinite(p.drift_per_m))
    fail("drift_per_m must be finite and >= 0, got " + std::to_string(p.drift_per_m));
  if (!(p.prune_below >= 0.0 && p.prune_below < 0.1))
    fail("prune_below must be in [0, 0.1), got " + std::to_string(p.prune_below));
  if (p.prior_m_per_cell != ScaleBankParams::kUnsetScale && !(p.prior_m_per_cell > 0.0 && std::isfinite(p.prior_m_per_cell)))
    fail("prior_m_per_cell must be > 0, got " + std::to_string(p.prior_m_per_cell));
  if (!(p.wall_crossing_penalty > 0.0 && p.wall_crossing_penalty <= 1.0))
    fail("wall_crossing_penalty must be in (0, 1], got " + std::to_string(p.wall_crossing_penalty));
  if (!(p.search_until_log_spread > 0.0) || !std::isfinite(p.search_until_log_spread))
    fail("search_until_log_spread must be > 0, got " + std::to_string(p.search_until_log_spread));
  if (!(p.prior_log_sigma > 0.0) || !std::isfinite(p.prior_log_sigma))
    fail("prior_log_sigma must be > 0, got " + std::to_string(p.prior_log_sigma));
}

// Scales log-spaced from lo to hi: as many steps of at most `ratio` as it takes, the ends included.
std::vector<double> log_steps(double lo, double hi, double ratio) {
  if (hi <= lo) return {lo};
  const int steps = static_cast<int>(std::ceil(std::log(hi / lo) / std::log(ratio) - 1e-9));
  std::vector<double> out;
  for (int i = 0; i <= steps; ++i) out.push_back(lo * std::pow(hi / lo, static_cast<double>(i) / steps));
  return out;
}

}  // namespace

ScaleBank::ScaleBank(const CoarseMap& map, const DbfParams& filter, const ScaleBankParams& params,
                     const LocalOccupancyParams& grid, double grid_scale_m_per_cell, const ObservationDrawParams& draw)
    : params_((validate(params), params)),
      grid_(grid),
      grid_scale_m_per_cell_(grid_scale_m_per_cell),
      drawer_(draw) {
  if (!(grid_scale_m_per_cell > 0.0) || !std::isfinite(grid_scale_m_per_cell))
    throw std::invalid_argument("scale bank: the grid's cell size must be > 0");
  build_layers(map, filter);
  reset();
}

void ScaleBank::build_layers(const CoarseMap& map, const DbfParams& filter) {
  const std::vector<double> steps = log_steps(params_.min_m_per_cell, params_.max_m_per_cell, params_.ratio);
  const int n = static_cast<int>(steps.size());
  // Index of each (ix, iy) pair kept, -1 when its aspect is out of bounds.
  std::vector<int> index(static_cast<std::size_t>(n * n), -1);
  std::vector<std::array<int, 2>> at;
  const double max_log_aspect = std::log(1.0 + params_.max_aspect) + 1e-9;
  for (int ix = 0; ix < n; ++ix) {
    for (int iy = 0; iy < n; ++iy) {
      if (!params_.per_axis && ix != iy) continue;
      if (params_.per_axis && std::abs(std::log(steps[static_cast<std::size_t>(ix)] / steps[static_cast<std::size_t>(iy)])) > max_log_aspect)
        continue;
      index[static_cast<std::size_t>(ix * n + iy)] = static_cast<int>(at.size());
      at.push_back({ix, iy});
    }
  }
  if (at.size() > static_cast<std::size_t>(kMaxLayers)) {
    throw std::invalid_argument("scale bank: " + std::to_string(at.size()) + " layers is more than " +
                                std::to_string(kMaxLayers) + ": narrow the range or raise the ratio");
  }
  DbfParams layer_params = filter;
  if (at.size() > 1) layer_params.wall_crossing_penalty = params_.wall_crossing_penalty;
  fine_params_ = layer_params;
  // While the scale is open, one state per cell: the search costs a ninth (with 3 x 3 sub-cells).
  searching_ = at.size() > 1 && params_.search_without_subcells && layer_params.subcells > 1;
  if (searching_) layer_params.subcells = 1;
  const DiscreteBayesFilter fine_check(map, fine_params_);  // throws for bad filter params or map
  const DiscreteBayesFilter prototype(map, layer_params);
  layers_.reserve(at.size());
  for (const auto& [ix, iy] : at) {
    const double sx = steps[static_cast<std::size_t>(ix)], sy = steps[static_cast<std::size_t>(iy)];
    const double m_per_px_per_m = grid_.m_per_px / grid_scale_m_per_cell_;
    Layer l{sx, sy, 0.0, 0.0, prototype, LocalOccupancy({grid_.size_px, m_per_px_per_m * sx}),
            sx == sy ? LocalOccupancy({8, 1.0}) : LocalOccupancy({grid_.size_px, m_per_px_per_m * sy})};
    const double log_s = 0.5 * (std::log(l.sx) + std::log(l.sy));
    const double z = params_.prior_m_per_cell == ScaleBankParams::kUnsetScale
                         ? 0.0
                         : (log_s - std::log(params_.prior_m_per_cell)) / params_.prior_log_sigma;
    l.prior = std::exp(-0.5 * z * z);
    layers_.push_back(std::move(l));
  }
  // Chains of neighbours: along sx for each sy, and along sy for each sx (one chain when isotropic).
  for (int axis = 0; axis < (params_.per_axis ? 2 : 1); ++axis) {
    for (int fixed = 0; fixed < (params_.per_axis ? n : 1); ++fixed) {
      std::vector<int> chain;
      for (int v = 0; v < n; ++v) {
        const int ix = params_.per_axis ? (axis == 0 ? v : fixed) : v;
        const int iy = params_.per_axis ? (axis == 0 ? fixed : v) : v;
        const int k = index[static_cast<std::size_t>(ix * n + iy)];
        if (k >= 0) chain.push_back(k);
      }
      if (chain.size() > 1) chains_.push_back(std::move(chain));
    }
  }
  double total = 0.0;
  for (const Layer& l : layers_) total += l.prior;
  for (Layer& l : layers_) l.prior /= total;
  if (layers_.size() > 1) {
    drift_scratch_.assign(2, prototype);
    marginal_.assign(1, prototype);
  }
  map_ = map;
  parts_.reserve(layers_.size());
  part_weights_.reserve(layers_.size());
}

int ScaleBank::active_layers() const {
  return static_cast<int>(std::count_if(layers_.begin(), layers_.end(), [](const Layer& l) { return l.weight > 0.0; }));
}

// The scale has settled: every layer moves to sub-cell states, each cell's mass shared among its
// sub-cells (the position inside a cell was not tracked during the search anyway).
void ScaleBank::end_search() {
  searching_ = false;
  const DiscreteBayesFilter prototype(map_, fine_params_);
  for (Layer& l : layers_) {
    DiscreteBayesFilter fine = prototype;
    fine.spread_from(l.filter);
    l.filter = std::move(fine);
  }
  drift_scratch_.assign(2, prototype);
  marginal_.assign(1, prototype);
  marginal_stale_ = true;
}

bool ScaleBank::search_settled() const {
  if (!searching_) return false;
  const ScaleEstimate e = estimate();
  return std::max(e.x_log_spread, e.y_log_spread) <= params_.search_until_log_spread;
}

void ScaleBank::reset() {
  if (!searching_ && params_.search_without_subcells && fine_params_.subcells > 1 && layers_.size() > 1) {
    // Back to the search: rebuild the layers with one state per cell.
    DbfParams coarse = fine_params_;
    coarse.subcells = 1;
    const DiscreteBayesFilter prototype(map_, coarse);
    for (Layer& l : layers_) l.filter = prototype;
    drift_scratch_.assign(2, prototype);
    marginal_.assign(1, prototype);
    searching_ = true;
  }
  undrifted_m_ = 0.0;
  log_evidence_ = 0.0;
  log_uniform_evidence_ = 0.0;
  for (Layer& l : layers_) {
    l.filter.reset_uniform();
    l.weight = l.prior;
  }
  normalise_weights();
}

void ScaleBank::normalise_weights() {
  double total = 0.0;
  for (const Layer& l : layers_) total += l.weight;
  if (!(total > 0.0) || !std::isfinite(total)) {  // every layer was ruled out: start the weights again
    for (Layer& l : layers_) l.weight = l.prior;
    total = 1.0;
  }
  for (Layer& l : layers_) l.weight /= total;
  bool pruned = false;
  for (Layer& l : layers_) {
    if (l.weight > 0.0 && l.weight < params_.prune_below) {
      l.weight = 0.0;
      pruned = true;
    }
  }
  if (pruned) normalise_weights();
  marginal_stale_ = true;
}

// Draws the observation with the robot's forward axis at `forward_scale` and its left axis at
// `side_scale` metres per cell into `out`, whose pixels span patch cells of the grid.
// `out` is at forward_scale's metres per pixel already (Layer::grid_cols / grid_rows).
void ScaleBank::draw(const Observation& obs, double forward_scale, double side_scale, LocalOccupancy& out) {
  drawer_.draw(obs, forward_scale / side_scale, out);
}

void ScaleBank::measure(const Scan& scan) { measure(Observation{&scan, {}}); }

void ScaleBank::measure(const Observation& obs) {
  // Every layer's evidence first, then the weights, which compare each layer with the best.
  const double beta = params_.evidence_exponent;
  double best = -std::numeric_limits<double>::infinity();
  for (Layer& l : layers_) {
    if (l.weight == 0.0) continue;
    draw(obs, l.sx, l.sy, l.grid_cols);  // facing E/W: forward along the columns
    if (l.sx == l.sy) {
      l.filter.measure(l.grid_cols);
    } else {
      draw(obs, l.sy, l.sx, l.grid_rows);  // facing N/S: forward along the rows
      l.filter.measure(l.grid_cols, l.grid_rows);
    }
    best = std::max(best, l.filter.last_log_evidence());
  }
  log_evidence_ = best;
  log_uniform_evidence_ = -std::numeric_limits<double>::infinity();  // until every layer has been summed
  if (!std::isfinite(best)) return;  // every layer underflowed: no scale is told apart
  double mixed = 0.0;  // sum of weight x exp(evidence - best), the weights still the prior's
  double uniform = 0.0;  // the same of the uniform evidence (relative to the same best)
  for (const Layer& l : layers_) {
    if (l.weight == 0.0) continue;
    const double e = l.filter.last_log_evidence(), u = l.filter.last_log_uniform_evidence();
    if (std::isfinite(e)) mixed += l.weight * std::exp(e - best);
    if (std::isfinite(u)) uniform += l.weight * std::exp(u - best);
  }
  log_evidence_ = best + std::log(mixed);
  log_uniform_evidence_ = uniform > 0.0 ? best + std::log(uniform) : -std::numeric_limits<double>::infinity();
  for (Layer& l : layers_) {
    if (l.weight == 0.0) continue;
    const double e = l.filter.last_log_evidence();
    l.weight = std::isfinite(e) ? l.weight * std::exp(beta * (e - best)) : 0.0;
  }
  normalise_weights();
  if (search_settled()) end_search();
}

void ScaleBank::predict_travel(double metres, double sigma_fraction) {
  if (!(metres >= 0.0) || !std::isfinite(metres))
    throw std::invalid_argument("scale bank: a forward travel must be finite and >= 0 m, got " + std::to_string(metres));
  const double cap = DiscreteBayesFilter::kMaxTravelCells;
  double best = -std::numeric_limits<double>::infinity();
  for (Layer& l : layers_) {
    if (l.weight == 0.0) continue;
    l.filter.predict_travel(std::min(cap, metres / l.sx), std::min(cap, metres / l.sy), sigma_fraction);
    best = std::max(best, l.filter.last_log_travel_evidence());
  }
  // With a wall-crossing penalty, a scale whose walls the robot would have driven through loses
  // weight (not tempered: it is a count of impossible cells, not an over-sharpened score).
  if (std::isfinite(best) && layers_.size() > 1) {
    for (Layer& l : layers_) {
      if (l.weight == 0.0) continue;
      const double e = l.filter.last_log_travel_evidence();
      l.weight = std::isfinite(e) ? l.weight * std::exp(e - best) : 0.0;
    }
    normalise_weights();
  }
  // Drift is linear in the mass and slow: applied once the travel since the last time makes it
  // worth a pass over every layer (each pass costs about a measurement).
  undrifted_m_ += metres;
  if (layers_.size() > 1 && undrifted_m_ * params_.drift_per_m >= kDriftBatch) {
    drift(std::min(0.25, undrifted_m_ * params_.drift_per_m));
    undrifted_m_ = 0.0;
  }
  marginal_stale_ = true;
}

// Along each chain of neighbouring scales (one chain for isotropic layers; per axis, one per row
// and per column of the (sx, sy) grid): m_k <- (1 - n_k rho) m_k + rho (m_{k-1} + m_{k+1}) on the
// joint mass m_k = pi_k b_k, n_k the number of neighbours in the chain, then split again into pi_k
// and b_k. The chain is mixed in order, so the previous layer's belief from before its own mixing
// is kept aside (drift_scratch_[0]) for the next one.
void ScaleBank::drift(double rho) {
  if (rho <= 0.0) return;
  for (const std::vector<int>& chain : chains_) drift_chain(chain, rho);
  normalise_weights();
}

void ScaleBank::drift_chain(const std::vector<int>& chain, double rho) {
  old_weight_.resize(chain.size());
  for (std::size_t i = 0; i < chain.size(); ++i) old_weight_[i] = layers_[static_cast<std::size_t>(chain[i])].weight;
  for (std::size_t i = 0; i < chain.size(); ++i) {
    Layer& l = layers_[static_cast<std::size_t>(chain[i])];
    const bool has_prev = i > 0, has_next = i + 1 < chain.size();
    const double stay = 1.0 - rho * ((has_prev ? 1.0 : 0.0) + (has_next ? 1.0 : 0.0));
    const double prev_w = has_prev ? old_weight_[i - 1] : 0.0, next_w = has_next ? old_weight_[i + 1] : 0.0;
    const double w = stay * old_weight_[i] + rho * (prev_w + next_w);
    const bool touched = old_weight_[i] > 0.0 || prev_w > 0.0 || next_w > 0.0;
    if (touched) drift_scratch_[1].copy_belief_from(l.filter);  // before mixing, for the next layer
    if (w >= params_.prune_below) {
      parts_.clear();
      part_weights_.clear();
      const auto add = [this, w](const DiscreteBayesFilter& f, double m) {
        if (m <= 0.0) return;
        parts_.push_back(&f);
        part_weights_.push_back(m / w);
      };
      add(l.filter, stay * old_weight_[i]);
      if (has_prev) add(drift_scratch_[0], rho * prev_w);
      if (has_next) add(layers_[static_cast<std::size_t>(chain[i + 1])].filter, rho * next_w);
      const bool only_itself = parts_.size() == 1 && parts_[0] == &l.filter;  // nothing to mix in
      if (!parts_.empty() && !only_itself) l.filter.set_mixture(parts_, part_weights_);
      l.weight = w;
    } else {
      l.weight = 0.0;
    }
    std::swap(drift_scratch_[0], drift_scratch_[1]);
  }
}

void ScaleBank::predict_turn(Turn turn) {
  for (Layer& l : layers_)
    if (l.weight > 0.0) l.filter.predict_turn(turn);
  marginal_stale_ = true;
}

void ScaleBank::mix_uniform(double w) {
  for (Layer& l : layers_)
    if (l.weight > 0.0) l.filter.mix_uniform(w);
  marginal_stale_ = true;
}

const DiscreteBayesFilter& ScaleBank::marginal() const {
  if (layers_.size() == 1) return layers_[0].filter;
  if (marginal_stale_) {
    parts_.clear();
    part_weights_.clear();
    for (const Layer& l : layers_) {
      if (l.weight == 0.0) continue;
      parts_.push_back(&l.filter);
      part_weights_.push_back(l.weight);
    }
    marginal_[0].set_mixture(parts_, part_weights_);
    marginal_stale_ = false;
  }
  return marginal_[0];
}

ScaleEstimate ScaleBank::estimate() const {
  if (layers_.size() == 1) return {layers_[0].sx, layers_[0].sy, 0.0, 0.0};  // exact, not through log/exp
  double mx = 0.0, my = 0.0;
  for (const Layer& l : layers_) {
    mx += l.weight * std::log(l.sx);
    my += l.weight * std::log(l.sy);
  }
  double vx = 0.0, vy = 0.0;
  for (const Layer& l : layers_) {
    vx += l.weight * (std::log(l.sx) - mx) * (std::log(l.sx) - mx);
    vy += l.weight * (std::log(l.sy) - my) * (std::log(l.sy) - my);
  }
  return {std::exp(mx), std::exp(my), std::sqrt(vx), std::sqrt(vy)};
}

}  // namespace cmn
