// ParticleFilter's check of rivals before an arrival (ParticleFilterParams::rival_window_scans):
// the window of recent scans, its likelihood at a pose, and the search of the seeding grid.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "estimators/particle_filter.hpp"

namespace cmn {

void ParticleFilter::remember_scan(const Scan& scan, const Pose2& odometry) {
  const int capacity = params_.rival_window_scans;
  if (capacity == 0) return;
  const auto at = [&](int i) { return (window_head_ - window_count_ + i + capacity) % capacity; };
  int slot = 0;
  bool replace = false;
  if (window_count_ >= 2) {
    const Pose2 since = window_[static_cast<std::size_t>(at(window_count_ - 2))].odometry.between(odometry);
    replace = since.position_m.norm() < params_.rival_window_spacing_m &&
              std::abs(since.yaw_rad) < params_.rival_window_spacing_rad;
  }
  slot = replace ? at(window_count_ - 1) : window_head_;
  Beam* out = window_beams_.data() + static_cast<std::size_t>(slot) * static_cast<std::size_t>(params_.rival_beams_per_scan);
  const int beams = prepare_beams(scan, out, static_cast<std::size_t>(params_.rival_beams_per_scan));
  if (beams == 0) return;  // nothing to place; a replaced slot keeps its earlier beams
  window_[static_cast<std::size_t>(slot)] = WindowScan{odometry, beams};
  if (!replace) {
    window_head_ = (window_head_ + 1) % capacity;
    window_count_ = std::min(window_count_ + 1, capacity);
  }
}

// Every window scan's rays in the frame of `odometry`, oldest scan first.
void ParticleFilter::place_window(const Pose2& odometry) {
  const int capacity = params_.rival_window_scans;
  std::size_t r = 0;
  for (int i = 0; i < window_count_; ++i) {
    const auto slot = static_cast<std::size_t>((window_head_ - window_count_ + i + capacity) % capacity);
    const WindowScan& w = window_[slot];
    const Pose2 rel = odometry.between(w.odometry);
    const Beam* b = window_beams_.data() + slot * static_cast<std::size_t>(params_.rival_beams_per_scan);
    for (int k = 0; k < w.beams; ++k, ++r) {
      const Eigen::Vector2d end = rel.transform(Eigen::Vector2d(b[k].x_m, b[k].y_m));
      window_rays_[r] = WindowRay{static_cast<float>(rel.x()), static_cast<float>(rel.y()), static_cast<float>(end.x()),
                                  static_cast<float>(end.y())};
    }
    window_ray_count_[static_cast<std::size_t>(i)] = w.beams;
  }
}

// As the measurement scores one scan (field_scores, every end scored), summed over the window's
// scans, each counting beams_effective beams; a scan taken from a cell that is not free costs
// outside_free_factor, so the path the window implies must run through free space.
double ParticleFilter::window_log_likelihood(const Particle& q) const {
  const float inv_s = std::exp(-q.log_s);
  const float c = std::cos(q.yaw) * inv_s, s = std::sin(q.yaw) * inv_s;
  double total = 0.0;
  const WindowRay* ray = window_rays_.data();
  for (int i = 0; i < window_count_; ++i) {
    const int n = window_ray_count_[static_cast<std::size_t>(i)];
    const float ox = q.x + c * ray->ox - s * ray->oy;
    const float oy = q.y - (s * ray->ox + c * ray->oy);
    float sum = 0.0f;
    for (int k = 0; k < n; ++k, ++ray) {
      const float ex = q.x + c * ray->ex - s * ray->ey;
      const float ey = q.y - (s * ray->ex + c * ray->ey);
      const std::ptrdiff_t e = field_.index_of(ex, ey);
      const std::ptrdiff_t m = field_.index_of(0.5f * (ox + ex), 0.5f * (oy + ey));
      sum += e < 0 ? outside_end_log_ : end_log_lik_[static_cast<std::size_t>(e)];
      sum += m < 0 ? outside_ray_log_ : ray_log_[static_cast<std::size_t>(m)];
    }
    total += static_cast<double>(sum) * params_.beams_effective / static_cast<double>(n);
    if (!map_.is_free({static_cast<int>(std::floor(oy)), static_cast<int>(std::floor(ox))})) total += outside_free_log_;
  }
  return total;
}

// Coordinate ascent from q over position, heading and (when the prior has a range) scale: steps
// of 0.25 cells, 2.5 degrees and 0.05 in log scale, halved after each of four rounds. The grid's
// poses are 0.5 cells and 5 degrees apart, too coarse to compare with the refined estimate.
double ParticleFilter::refine_on_window(Particle& q, double log_scale_lo, double log_scale_hi) const {
  const double lo = std::max(log_scale_lo, std::log(params_.scale_min_m_per_cell));
  const double hi = std::min(log_scale_hi, std::log(params_.scale_max_m_per_cell));
  std::array<float, 4> step{0.25f, 0.25f, 0.0436f, hi > lo ? 0.05f : 0.0f};
  double best = window_log_likelihood(q);
  for (int round = 0; round < 4; ++round) {
    bool improved = true;
    for (int iteration = 0; improved && iteration < 20; ++iteration) {
      improved = false;
      for (std::size_t dim = 0; dim < step.size(); ++dim) {
        if (step[dim] == 0.0f) continue;
        for (const float sign : {1.0f, -1.0f}) {
          Particle t = q;
          float* v = dim == 0 ? &t.x : dim == 1 ? &t.y : dim == 2 ? &t.yaw : &t.log_s;
          *v += sign * step[dim];
          t.yaw = static_cast<float>(wrap_angle_rad(t.yaw));
          t.log_s = static_cast<float>(std::clamp(static_cast<double>(t.log_s), lo, hi));
          const double score = window_log_likelihood(t);
          if (score > best) {
            best = score;
            q = t;
            improved = true;
          }
        }
      }
    }
    for (float& s : step) s *= 0.5f;
  }
  return best;
}

RivalCheck ParticleFilter::check_rivals(const ParticleEstimate& estimate, const Pose2& odometry, bool reseed) {
  RivalCheck out;
  out.scans = window_count_;
  if (params_.rival_window_scans == 0 || window_count_ == 0 || seed_grid_.poses == 0 || !(estimate.best.scale_m_per_cell > 0.0)) {
    return out;
  }
  out.checked = true;
  place_window(odometry);
  const double est_log_s = clamp_log_scale(std::log(estimate.best.scale_m_per_cell));
  const double span = std::log(params_.rival_scale_ratio);
  const double lo = est_log_s - span, hi = est_log_s + span;
  // Grid poses whose scale box misses the band score nothing (and are not drawn by a reseed).
  const double half_box = 0.5 * (std::log(params_.scale_max_m_per_cell) - std::log(params_.scale_min_m_per_cell)) /
                          seed_grid_.scale_steps;
  score_grid([&](const Particle& q) {
    return q.log_s >= lo - half_box && q.log_s <= hi + half_box
               ? window_log_likelihood(q)
               : -std::numeric_limits<double>::infinity();
  });

  Particle est{static_cast<float>(estimate.best.x_cells), static_cast<float>(estimate.best.y_cells),
               static_cast<float>(estimate.best.yaw_rad), static_cast<float>(est_log_s)};
  out.estimate_log = refine_on_window(est, lo, hi);

  const auto distinct = [&](const Particle& a, const Particle& b) {
    return std::hypot(a.x - b.x, a.y - b.y) > params_.rival_distinct_cells ||
           std::abs(wrap_angle_rad(a.yaw - b.yaw)) > params_.rival_distinct_yaw_rad;
  };
  // The best grid poses distinct from the estimate and from each other, best first.
  std::array<Particle, kMaxRivalCandidates> candidates{};
  int found = 0;
  for (; found < params_.rival_candidates; ++found) {
    float best = -std::numeric_limits<float>::infinity();
    std::size_t best_index = seed_grid_.poses;
    for (std::size_t i = 0; i < seed_grid_.poses; ++i) {
      if (!(seed_log_[i] > best)) continue;
      const Particle p = grid_pose(i);
      bool ok = distinct(p, est);
      for (int k = 0; k < found && ok; ++k) ok = distinct(p, candidates[static_cast<std::size_t>(k)]);
      if (!ok) continue;
      best = seed_log_[i];
      best_index = i;
    }
    if (best_index == seed_grid_.poses) break;
    candidates[static_cast<std::size_t>(found)] = grid_pose(best_index);
  }
  out.rival_log = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < found; ++k) {
    Particle p = candidates[static_cast<std::size_t>(k)];
    const double score = refine_on_window(p, lo, hi);
    if (!distinct(p, est) || !(score > out.rival_log)) continue;  // it climbed into the estimate
    out.rival_log = score;
    out.rival_x_cells = p.x;
    out.rival_y_cells = p.y;
    out.rival_yaw_rad = p.yaw;
    out.rival_scale_m_per_cell = std::exp(static_cast<double>(p.log_s));
  }
  const double margin = params_.rival_margin_nats + params_.rival_margin_per_misfit * std::max(0.0, -out.estimate_log);
  out.contested = out.rival_log > out.estimate_log + margin;
  if (out.contested && reseed) out.reseeded = reseed_from_window();
  return out;
}

// Resample, keep 1 - rival_reseed_fraction of the set (evenly through it) and draw the rest from
// the window's grid likelihood, tempered as seeding is; equal weights.
std::size_t ParticleFilter::reseed_from_window() {
  resample(true);
  const std::size_t poses = seed_grid_.poses;
  float max_log = -std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < poses; ++i) max_log = std::max(max_log, seed_log_[i]);
  const auto temper = static_cast<float>(params_.seed_temper);
  double total = 0.0;
  for (std::size_t i = 0; i < poses; ++i) {
    seed_log_[i] = std::exp(temper * (seed_log_[i] - max_log));
    total += seed_log_[i];
  }
  const std::size_t all = std::min(params_.max_particles, std::max(n_, params_.rival_reseed_particles));
  const auto drawn = static_cast<std::size_t>(std::llround(params_.rival_reseed_fraction * static_cast<double>(all)));
  const std::size_t kept = all - drawn;
  for (std::size_t j = 0; j < kept; ++j) {
    const std::size_t src = j * n_ / kept;
    nx_[j] = x_[src];
    ny_[j] = y_[src];
    nyaw_[j] = yaw_[src];
    nlog_s_[j] = log_s_[src];
    ninjected_[j] = 0;
  }
  swap_in_targets();
  n_ = all;
  if (drawn > 0) draw_from_grid(kept, drawn, total);
  std::fill_n(w_.begin(), n_, 1.0 / static_cast<double>(n_));
  return drawn;
}

}  // namespace cmn
