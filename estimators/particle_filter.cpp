#include "estimators/particle_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "estimators/scan_occupancy.hpp"

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::uint64_t kEmptyKey = std::numeric_limits<std::uint64_t>::max();
// Samples of the signed distance field per cell side, and the most samples a field may hold
// (a 1000 x 1000 cell map at 4 per cell; larger maps get fewer per cell).
constexpr int kFieldSamplesPerCell = 4;
constexpr double kMaxFieldSamples = 16e6;
// The most bins estimate() keeps (rows x cols x sectors); a larger map clusters blocks of cells.
constexpr double kMaxClusterBins = 8e6;

void fail(const std::string& what) { throw std::invalid_argument("particle filter: " + what); }

void require_nonneg(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be >= 0, got " + std::to_string(v));
}
void require_pos(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) fail(std::string(name) + " must be > 0, got " + std::to_string(v));
}
void require_unit(double v, const char* name) {
  if (!(v > 0.0 && v < 1.0)) fail(std::string(name) + " must be in (0, 1), got " + std::to_string(v));
}

int field_samples_per_cell(const CoarseMap& map) {
  const double cells = static_cast<double>(map.rows()) * map.cols();
  const int fit = static_cast<int>(std::floor(std::sqrt(kMaxFieldSamples / cells)));
  return std::clamp(fit, 1, kFieldSamplesPerCell);
}

std::size_t next_pow2(std::size_t v) {
  std::size_t p = 1;
  while (p < v) p <<= 1;
  return p;
}

// A 64-bit mix of the bin coordinates (splitmix64's finaliser).
std::uint64_t mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Angle difference in [-pi, pi] folded to its smaller magnitude against a turn of pi: AMCL's
// guard that a reversal does not count as a half-turn of rotation noise.
double rot_noise_magnitude(double rot) {
  const double a = std::abs(wrap_angle_rad(rot));
  return std::min(a, kPi - a);
}

}  // namespace

void ParticleFilterParams::validate() const {
  if (min_particles < 1) fail("min_particles must be >= 1");
  if (max_particles < min_particles) {
    fail("max_particles (" + std::to_string(max_particles) + ") must be >= min_particles (" +
         std::to_string(min_particles) + ")");
  }
  if (max_particles > 10'000'000) fail("max_particles " + std::to_string(max_particles) + " exceeds 10000000");
  if (initial_particles < min_particles || initial_particles > max_particles) {
    fail("initial_particles " + std::to_string(initial_particles) + " is outside [min_particles, max_particles]");
  }
  require_pos(scale_min_m_per_cell, "scale_min_m_per_cell");
  require_pos(scale_max_m_per_cell, "scale_max_m_per_cell");
  if (scale_max_m_per_cell < scale_min_m_per_cell) fail("scale_max_m_per_cell must be >= scale_min_m_per_cell");
  require_nonneg(scale_drift_per_sqrt_m, "scale_drift_per_sqrt_m");
  require_nonneg(alpha1, "alpha1");
  require_nonneg(alpha2, "alpha2");
  require_nonneg(alpha3, "alpha3");
  require_nonneg(alpha4, "alpha4");
  if (max_beams < 1 || max_beams > 4096) fail("max_beams " + std::to_string(max_beams) + " is outside 1..4096");
  require_pos(hit_sigma_cells, "hit_sigma_cells");
  if (!(wall_depth_cells >= 0.0 && wall_depth_cells <= 4.0)) fail("wall_depth_cells must be in [0, 4]");
  require_unit(z_rand, "z_rand");
  if (!(blocked_ray_factor > 0.0 && blocked_ray_factor <= 1.0)) fail("blocked_ray_factor must be in (0, 1]");
  require_pos(beams_effective, "beams_effective");
  require_nonneg(beam_skip_cells, "beam_skip_cells");
  if (!(beam_skip_threshold >= 0.0 && beam_skip_threshold <= 1.0)) fail("beam_skip_threshold must be in [0, 1]");
  if (!(beam_skip_max_fraction >= 0.0 && beam_skip_max_fraction <= 1.0)) fail("beam_skip_max_fraction must be in [0, 1]");
  if (beam_skip_sample < 1 || beam_skip_sample > 100000) fail("beam_skip_sample must be 1..100000");
  if (!(outside_free_factor > 0.0 && outside_free_factor <= 1.0)) fail("outside_free_factor must be in (0, 1]");
  if (patch_cells < 3 || patch_cells > 31 || patch_cells % 2 == 0) {
    fail("patch_cells " + std::to_string(patch_cells) + " must be odd, 3..31");
  }
  if (patch_samples_per_cell < 1 || patch_samples_per_cell > 8) fail("patch_samples_per_cell must be 1..8");
  require_pos(patch_sigma, "patch_sigma");
  if (!(resample_ess_fraction > 0.0 && resample_ess_fraction <= 1.0)) fail("resample_ess_fraction must be in (0, 1]");
  require_unit(kld_epsilon, "kld_epsilon");
  require_pos(kld_z, "kld_z");
  require_pos(kld_bin_cells, "kld_bin_cells");
  require_pos(kld_bin_yaw_rad, "kld_bin_yaw_rad");
  require_pos(kld_bin_log_scale, "kld_bin_log_scale");
  require_unit(alpha_slow, "alpha_slow");
  require_unit(alpha_fast, "alpha_fast");
  if (!(alpha_slow < alpha_fast)) fail("alpha_slow must be < alpha_fast");
  require_nonneg(roughen_cells, "roughen_cells");
  require_nonneg(roughen_yaw_rad, "roughen_yaw_rad");
  require_nonneg(roughen_log_scale, "roughen_log_scale");
  if (!(injection_ratio > 0.0 && injection_ratio <= 1.0)) fail("injection_ratio must be in (0, 1]");
  require_pos(lost_fit_nats, "lost_fit_nats");
  if (injection_candidates < 1 || injection_candidates > 1000) fail("injection_candidates must be 1..1000");
  if (!(max_injection_fraction >= 0.0 && max_injection_fraction <= 1.0)) fail("max_injection_fraction must be in [0, 1]");
  if (seed_per_cell_side < 0 || seed_per_cell_side > 8) fail("seed_per_cell_side must be 0..8");
  if (seed_yaw_steps < 4 || seed_yaw_steps > 720) fail("seed_yaw_steps must be 4..720");
  require_pos(seed_log_scale_step, "seed_log_scale_step");
  if (!(seed_temper > 0.0 && seed_temper <= 1.0)) fail("seed_temper must be in (0, 1]");
  if (seed_max_poses < 1000 || seed_max_poses > 100'000'000) fail("seed_max_poses must be 1000..100000000");
  if (cluster_yaw_sectors < 1 || cluster_yaw_sectors > 360) fail("cluster_yaw_sectors must be 1..360");
  if (!(confident_mass > 0.0 && confident_mass <= 1.0)) fail("confident_mass must be in (0, 1]");
  require_pos(confident_position_std_cells, "confident_position_std_cells");
  require_pos(confident_yaw_std_rad, "confident_yaw_std_rad");
  if (!(confident_second_mass >= 0.0 && confident_second_mass < 1.0)) fail("confident_second_mass must be in [0, 1)");
  if (rival_window_scans < 0 || rival_window_scans > 64) fail("rival_window_scans must be 0..64");
  require_nonneg(rival_window_spacing_m, "rival_window_spacing_m");
  require_nonneg(rival_window_spacing_rad, "rival_window_spacing_rad");
  if (rival_beams_per_scan < 1 || rival_beams_per_scan > 4096) fail("rival_beams_per_scan must be 1..4096");
  if (!std::isfinite(rival_margin_nats)) fail("rival_margin_nats must be finite");
  require_nonneg(rival_margin_per_misfit, "rival_margin_per_misfit");
  require_pos(rival_distinct_cells, "rival_distinct_cells");
  require_pos(rival_distinct_yaw_rad, "rival_distinct_yaw_rad");
  if (!(rival_scale_ratio >= 1.0) || !std::isfinite(rival_scale_ratio)) fail("rival_scale_ratio must be >= 1");
  if (rival_candidates < 1 || rival_candidates > kMaxRivalCandidates) {
    fail("rival_candidates must be 1.." + std::to_string(kMaxRivalCandidates));
  }
  if (!(rival_reseed_fraction >= 0.0 && rival_reseed_fraction <= 1.0)) fail("rival_reseed_fraction must be in [0, 1]");
  if (rival_reseed_particles < 1) fail("rival_reseed_particles must be >= 1");
}

CellIndex ParticleEstimate::cell() const {
  return {static_cast<int>(std::floor(best.y_cells)), static_cast<int>(std::floor(best.x_cells))};
}

ParticleFilter::ParticleFilter(const CoarseMap& map, const ParticleFilterParams& params, std::uint64_t seed)
    : map_(map), params_(params), rng_(static_cast<std::uint32_t>(seed ^ (seed >> 32))) {
  params_.validate();
  if (map_.empty()) fail("the map is empty");
  for (int r = 0; r < map_.rows(); ++r)
    for (int c = 0; c < map_.cols(); ++c)
      if (map_.is_free({r, c})) free_cells_.push_back(static_cast<std::int32_t>(map_.index({r, c})));
  if (free_cells_.empty()) fail("the map has no free cell");
  field_ = SignedDistanceField(map_, field_samples_per_cell(map_));

  // Per field sample, what a beam end there scores and what a ray middle there costs (log).
  const double two_sigma2 = 2.0 * params_.hit_sigma_cells * params_.hit_sigma_cells;
  auto end_log = [&](double d) {
    d = d >= 0.0 ? d : std::max(0.0, -d - params_.wall_depth_cells);
    return static_cast<float>(std::log((1.0 - params_.z_rand) * std::exp(-d * d / two_sigma2) + params_.z_rand));
  };
  end_log_lik_.resize(field_.samples());
  ray_log_.resize(field_.samples());
  const float blocked = static_cast<float>(std::log(params_.blocked_ray_factor));
  for (std::size_t i = 0; i < field_.samples(); ++i) {
    const float d = field_.sample(i);
    end_log_lik_[i] = end_log(d);
    ray_log_[i] = d < -0.5f ? blocked : 0.0f;
  }
  outside_end_log_ = end_log(SignedDistanceField::kOutsideCells);
  explained_end_log_ = end_log(params_.beam_skip_cells) - 1e-6f;
  outside_ray_log_ = blocked;
  outside_free_log_ = static_cast<float>(std::log(params_.outside_free_factor));

  const std::size_t cap = params_.max_particles;
  for (auto* v : {&x_, &y_, &yaw_, &log_s_, &nx_, &ny_, &nyaw_, &nlog_s_}) v->resize(cap);
  w_.resize(cap);
  log_w_.resize(cap);
  log_all_.resize(cap);
  injected_.resize(cap);
  ninjected_.resize(cap);
  beams_.resize(static_cast<std::size_t>(params_.max_beams));
  end_weight_.assign(beams_.size(), 1.0f);
  all_ends_.assign(beams_.size(), 1.0f);
  beam_explained_.assign(beams_.size(), 0);
  patch_offsets_.resize(static_cast<std::size_t>(params_.patch_cells * params_.patch_samples_per_cell));
  for (std::size_t k = 0; k < patch_offsets_.size(); ++k) {
    patch_offsets_[k] = static_cast<float>((static_cast<double>(k) + 0.5) / params_.patch_samples_per_cell -
                                           0.5 * params_.patch_cells);
  }
  // The patch's local occupancy spans the patch at the largest scale a particle may take.
  const int patch_px = 128;
  patch_grid_ = LocalOccupancy(
      LocalOccupancyParams{patch_px, params_.patch_cells * params_.scale_max_m_per_cell / patch_px});

  kld_keys_.assign(next_pow2(2 * cap), kEmptyKey);
  kld_mass_.assign(kld_keys_.size(), 0.0);

  const double cells = static_cast<double>(map_.rows()) * map_.cols();
  cluster_block_ = std::max(1, static_cast<int>(std::ceil(std::sqrt(cells * params_.cluster_yaw_sectors / kMaxClusterBins))));
  cluster_rows_ = (map_.rows() + cluster_block_ - 1) / cluster_block_;
  cluster_cols_ = (map_.cols() + cluster_block_ - 1) / cluster_block_;
  bin_slot_.assign(static_cast<std::size_t>(cluster_rows_) * static_cast<std::size_t>(cluster_cols_) *
                       static_cast<std::size_t>(params_.cluster_yaw_sectors),
                   -1);
  slot_bin_.resize(cap);
  slot_cluster_.resize(cap);
  slot_mass_.resize(cap);
  particle_slot_.resize(cap);
  queue_.resize(cap);
  cluster_mass_.resize(cap);

  plan_seed_grid();
  seed_log_.resize(seed_grid_.poses);
  const auto window = static_cast<std::size_t>(params_.rival_window_scans);
  const auto window_beams = window * static_cast<std::size_t>(params_.rival_beams_per_scan);
  window_.resize(window);
  window_beams_.resize(window_beams);
  window_rays_.resize(window_beams);
  window_ray_count_.resize(window);

  reset_uniform();
}

// Positions per cell, headings and scales of the seeding grid; coarsened until it fits
// seed_max_poses: positions first (a likelihood field is smooth over a fraction of a cell),
// then headings and scales in turn.
void ParticleFilter::plan_seed_grid() {
  seed_grid_ = SeedGrid{};
  if (params_.seed_per_cell_side == 0) return;
  const double span = std::log(params_.scale_max_m_per_cell) - std::log(params_.scale_min_m_per_cell);
  SeedGrid g;
  g.per_cell_side = params_.seed_per_cell_side;
  g.yaw_steps = params_.seed_yaw_steps;
  g.scale_steps = std::max(1, static_cast<int>(std::ceil(span / params_.seed_log_scale_step - 1e-9)));
  const auto poses = [&] {
    return free_cells_.size() * static_cast<std::size_t>(g.per_cell_side * g.per_cell_side) *
           static_cast<std::size_t>(g.yaw_steps) * static_cast<std::size_t>(g.scale_steps);
  };
  const auto over = [&] { return poses() > params_.seed_max_poses; };
  while (over() && g.per_cell_side > 1) --g.per_cell_side;
  // Headings and scales in turn down to 20 degrees and 4 scales, then each further.
  for (bool yaw_turn = true; over() && (g.yaw_steps > 18 || g.scale_steps > 4); yaw_turn = !yaw_turn) {
    if ((yaw_turn && g.yaw_steps > 18) || g.scale_steps <= 4) {
      g.yaw_steps = std::max(18, g.yaw_steps / 2);
    } else {
      g.scale_steps = std::max(4, (g.scale_steps + 1) / 2);
    }
  }
  while (over() && g.yaw_steps > 8) g.yaw_steps = std::max(8, g.yaw_steps / 2);
  while (over() && g.scale_steps > 1) g.scale_steps = std::max(1, g.scale_steps / 2);
  if (poses() > params_.seed_max_poses) return;  // a map too large to seed: uniform start
  g.poses = poses();
  seed_grid_ = g;
}

// The grid's poses in order: per free cell, positions row-major, then headings, then scales,
// innermost.
ParticleFilter::Particle ParticleFilter::grid_pose(std::size_t index) const {
  const SeedGrid& g = seed_grid_;
  const std::size_t per_cell = g.poses / free_cells_.size();
  const std::int32_t cell = free_cells_[index / per_cell];
  std::size_t r = index % per_cell;
  const auto k = static_cast<int>(r % static_cast<std::size_t>(g.scale_steps));
  r /= static_cast<std::size_t>(g.scale_steps);
  const auto a = static_cast<int>(r % static_cast<std::size_t>(g.yaw_steps));
  r /= static_cast<std::size_t>(g.yaw_steps);
  const auto px = static_cast<int>(r % static_cast<std::size_t>(g.per_cell_side));
  const auto py = static_cast<int>(r / static_cast<std::size_t>(g.per_cell_side));
  const double lo = std::log(params_.scale_min_m_per_cell);
  const double scale_step = (std::log(params_.scale_max_m_per_cell) - lo) / g.scale_steps;
  Particle q;
  q.x = static_cast<float>(cell % map_.cols() + (px + 0.5) / g.per_cell_side);
  q.y = static_cast<float>(cell / map_.cols() + (py + 0.5) / g.per_cell_side);
  q.yaw = static_cast<float>(-kPi + (a + 0.5) * (2.0 * kPi / g.yaw_steps));
  q.log_s = static_cast<float>(lo + (k + 0.5) * scale_step);
  return q;
}

// Low-variance sampling of the grid's weights; each particle uniform within its pose's box.
void ParticleFilter::draw_from_grid(std::size_t first, std::size_t count, double total) {
  const SeedGrid& g = seed_grid_;
  const std::size_t poses = g.poses;
  const double lo = std::log(params_.scale_min_m_per_cell);
  const double scale_step = (std::log(params_.scale_max_m_per_cell) - lo) / g.scale_steps;
  const double yaw_step = 2.0 * kPi / g.yaw_steps;
  const double side = 1.0 / g.per_cell_side;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double step = total / static_cast<double>(count);
  double u = unit(rng_) * step;
  double cumulative = seed_log_[0];
  std::size_t src = 0;
  for (std::size_t j = first; j < first + count; ++j, u += step) {
    while (u > cumulative && src + 1 < poses) cumulative += seed_log_[++src];
    const Particle c = grid_pose(src);
    x_[j] = static_cast<float>(c.x + (unit(rng_) - 0.5) * side);
    y_[j] = static_cast<float>(c.y + (unit(rng_) - 0.5) * side);
    yaw_[j] = static_cast<float>(wrap_angle_rad(c.yaw + (unit(rng_) - 0.5) * yaw_step));
    log_s_[j] = static_cast<float>(clamp_log_scale(c.log_s + (unit(rng_) - 0.5) * scale_step));
    injected_[j] = 0;
  }
}

MeasureResult ParticleFilter::seed_from_scan(const Scan& scan) {
  MeasureResult out;
  reset_uniform();
  if (seed_grid_.poses == 0) {
    out.effective_sample_size = static_cast<double>(n_);
    return out;
  }
  out.beams_used = prepare_beams(scan);
  if (out.beams_used == 0) {
    out.effective_sample_size = static_cast<double>(n_);
    return out;
  }
  const int beams = out.beams_used;
  score_grid([this, beams](const Particle& q) { return field_log_likelihood(q, beams_.data(), all_ends_.data(), beams); });
  const std::size_t poses = seed_grid_.poses;
  float max_log = -std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < poses; ++i) max_log = std::max(max_log, seed_log_[i]);
  // The evidence (untempered) for the fit averages; the tempered weights replace the scores.
  const float temper = static_cast<float>(params_.seed_temper);
  double evidence = 0.0, total = 0.0;
  for (std::size_t i = 0; i < poses; ++i) {
    const float d = seed_log_[i] - max_log;
    evidence += std::exp(static_cast<double>(d));
    seed_log_[i] = std::exp(temper * d);
    total += seed_log_[i];
  }
  out.log_mean_likelihood = max_log + std::log(evidence / static_cast<double>(poses));
  fit_slow_ = fit_fast_ = out.log_mean_likelihood;
  fit_started_ = true;
  last_beams_ = out.beams_used;

  draw_from_grid(0, n_, total);
  out.effective_sample_size = static_cast<double>(n_);
  return out;
}

ParticleFilter::Particle ParticleFilter::uniform_particle() {
  std::uniform_int_distribution<std::size_t> pick(0, free_cells_.size() - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::int32_t cell = free_cells_[pick(rng_)];
  const double lo = std::log(params_.scale_min_m_per_cell);
  const double hi = std::log(params_.scale_max_m_per_cell);
  Particle q;
  q.x = static_cast<float>(cell % map_.cols() + unit(rng_));
  q.y = static_cast<float>(cell / map_.cols() + unit(rng_));
  q.yaw = static_cast<float>(-kPi + 2.0 * kPi * unit(rng_));
  q.log_s = static_cast<float>(lo + (hi - lo) * unit(rng_));
  return q;
}

void ParticleFilter::draw_uniform(std::size_t i) {
  const Particle q = uniform_particle();
  x_[i] = q.x;
  y_[i] = q.y;
  yaw_[i] = q.yaw;
  log_s_[i] = q.log_s;
}

// Sensor-guided injection (after Lenser and Veloso's sensor resetting): the best of
// injection_candidates uniform draws under the last scan, so that a recovery's new particles
// start where the scan fits rather than anywhere. Scored by the likelihood field whatever the
// measurement model (the field is the cheap one).
void ParticleFilter::draw_injected(std::size_t i) {
  Particle best = uniform_particle();
  if (last_beams_ > 0 && params_.injection_candidates > 1) {
    double best_log = field_log_likelihood(best, last_beams_);
    for (int k = 1; k < params_.injection_candidates; ++k) {
      const Particle q = uniform_particle();
      const double l = field_log_likelihood(q, last_beams_);
      if (l > best_log) {
        best_log = l;
        best = q;
      }
    }
  }
  x_[i] = best.x;
  y_[i] = best.y;
  yaw_[i] = best.yaw;
  log_s_[i] = best.log_s;
}

void ParticleFilter::reset_uniform() {
  n_ = params_.initial_particles;
  for (std::size_t i = 0; i < n_; ++i) draw_uniform(i);
  std::fill_n(w_.begin(), n_, 1.0 / static_cast<double>(n_));
  std::fill_n(injected_.begin(), n_, std::uint8_t{0});
  fit_started_ = false;
  fit_slow_ = fit_fast_ = 0.0;
}

void ParticleFilter::reset_gaussian(double x_cells, double y_cells, double yaw_rad, double scale_m_per_cell,
                                    double position_std_cells, double yaw_std_rad, double log_scale_std) {
  if (!std::isfinite(x_cells) || !std::isfinite(y_cells) || !std::isfinite(yaw_rad)) fail("reset_gaussian: pose is not finite");
  require_pos(scale_m_per_cell, "reset_gaussian's scale");
  require_nonneg(position_std_cells, "reset_gaussian's position std");
  require_nonneg(yaw_std_rad, "reset_gaussian's yaw std");
  require_nonneg(log_scale_std, "reset_gaussian's log scale std");
  std::normal_distribution<float> g(0.0f, 1.0f);
  n_ = params_.initial_particles;
  const double ls = std::log(scale_m_per_cell);
  for (std::size_t i = 0; i < n_; ++i) {
    x_[i] = static_cast<float>(x_cells + position_std_cells * g(rng_));
    y_[i] = static_cast<float>(y_cells + position_std_cells * g(rng_));
    yaw_[i] = static_cast<float>(wrap_angle_rad(yaw_rad + yaw_std_rad * g(rng_)));
    log_s_[i] = static_cast<float>(clamp_log_scale(ls + log_scale_std * g(rng_)));
  }
  std::fill_n(w_.begin(), n_, 1.0 / static_cast<double>(n_));
  std::fill_n(injected_.begin(), n_, std::uint8_t{0});
  fit_started_ = false;
  fit_slow_ = fit_fast_ = 0.0;
}

double ParticleFilter::clamp_log_scale(double ls) const {
  return std::clamp(ls, std::log(params_.scale_min_m_per_cell), std::log(params_.scale_max_m_per_cell));
}

// AMCL's odometry model for a differential drive (Probabilistic Robotics table 5.6): the delta
// as a turn, a straight drive and a turn, each perturbed; the drive in metres becomes cells by
// each particle's own scale.
void ParticleFilter::predict(const Pose2& odom_delta) {
  const double dx = odom_delta.x(), dy = odom_delta.y(), dyaw = odom_delta.yaw_rad;
  if (!std::isfinite(dx) || !std::isfinite(dy) || !std::isfinite(dyaw)) return;
  if (dx == 0.0 && dy == 0.0 && dyaw == 0.0) return;
  double trans = std::hypot(dx, dy);
  double rot1 = trans < 1e-4 ? 0.0 : std::atan2(dy, dx);
  if (std::abs(rot1) > kPi / 2.0) {  // driving backwards: a reverse, not a half turn
    rot1 = wrap_angle_rad(rot1 + kPi);
    trans = -trans;
  }
  const double rot2 = wrap_angle_rad(dyaw - rot1);
  const double r1 = rot_noise_magnitude(rot1), r2 = rot_noise_magnitude(rot2), t = std::abs(trans);
  const double sd_rot1 = std::sqrt(params_.alpha1 * r1 * r1 + params_.alpha2 * t * t);
  const double sd_trans = std::sqrt(params_.alpha3 * t * t + params_.alpha4 * (r1 * r1 + r2 * r2));
  const double sd_rot2 = std::sqrt(params_.alpha1 * r2 * r2 + params_.alpha2 * t * t);
  const double sd_log_s = params_.scale_drift_per_sqrt_m * std::sqrt(t);
  const float lo = static_cast<float>(std::log(params_.scale_min_m_per_cell));
  const float hi = static_cast<float>(std::log(params_.scale_max_m_per_cell));
  std::normal_distribution<float> g(0.0f, 1.0f);
  for (std::size_t i = 0; i < n_; ++i) {
    const double a1 = rot1 + sd_rot1 * g(rng_);
    const double tr = trans + sd_trans * g(rng_);
    const double a2 = rot2 + sd_rot2 * g(rng_);
    const double cells = tr * std::exp(-static_cast<double>(log_s_[i]));
    const double heading = yaw_[i] + a1;
    x_[i] = static_cast<float>(x_[i] + cells * std::cos(heading));
    y_[i] = static_cast<float>(y_[i] - cells * std::sin(heading));
    yaw_[i] = static_cast<float>(wrap_angle_rad(heading + a2));
    if (sd_log_s > 0.0) log_s_[i] = std::clamp(static_cast<float>(log_s_[i] + sd_log_s * g(rng_)), lo, hi);
  }
}

int ParticleFilter::prepare_beams(const Scan& scan) { return prepare_beams(scan, beams_.data()); }

double ParticleFilter::scan_log_likelihood(const Scan& scan, double x_cells, double y_cells, double yaw_rad,
                                           double scale_m_per_cell) const {
  std::vector<Beam> beams(beams_.size());
  const int n = prepare_beams(scan, beams.data());
  if (n == 0 || !(scale_m_per_cell > 0.0)) return 0.0;
  const Particle q{static_cast<float>(x_cells), static_cast<float>(y_cells), static_cast<float>(yaw_rad),
                   static_cast<float>(std::log(scale_m_per_cell))};
  return field_log_likelihood(q, beams.data(), all_ends_.data(), n);
}

int ParticleFilter::prepare_beams(const Scan& scan, Beam* out) const { return prepare_beams(scan, out, beams_.size()); }

int ParticleFilter::prepare_beams(const Scan& scan, Beam* out, std::size_t most) const {
  const std::size_t n = std::min(scan.angles_rad.size(), scan.ranges_m.size());
  auto valid = [&](std::size_t k) {
    const float r = scan.ranges_m[k];
    return std::isfinite(r) && std::isfinite(scan.angles_rad[k]) && r > 0.0f && r >= scan.range_min_m &&
           r <= scan.range_max_m;
  };
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) count += valid(k) ? 1 : 0;
  if (count == 0) return 0;
  const std::size_t want = std::min(count, most);
  // Take the valid beams numbered floor(j * count / want), j = 0 .. want-1: evenly spread.
  std::size_t seen = 0, taken = 0;
  for (std::size_t k = 0; k < n && taken < want; ++k) {
    if (!valid(k)) continue;
    if (seen == taken * count / want) {
      const float r = scan.ranges_m[k], a = scan.angles_rad[k];
      out[taken++] = Beam{r * std::cos(a), r * std::sin(a)};
    }
    ++seen;
  }
  return static_cast<int>(taken);
}

MeasureResult ParticleFilter::measure(const Scan& scan) {
  MeasureResult out;
  out.beams_used = prepare_beams(scan);
  if (out.beams_used == 0) {
    out.effective_sample_size = effective_sample_size();
    return out;
  }
  if (params_.measurement == ParticleMeasurement::kLikelihoodField) {
    out.beams_skipped = decide_beam_skips(out.beams_used);
    measure_likelihood_field(out.beams_used);
  } else {
    measure_patch(scan);
  }
  // The recovery's averages follow the whole scan, skipped ends included: clutter is left out
  // of the weights, but a kidnapped robot's scan must still read as one that stopped fitting.
  const double fit = recovery_fit(out.beams_skipped > 0 ? log_all_.data() : log_w_.data());
  // log_w_ holds each particle's log likelihood; fold in the prior weights and normalise.
  double max_log = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n_; ++i) {
    log_w_[i] += std::log(std::max(w_[i], 1e-300));
    max_log = std::max(max_log, log_w_[i]);
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    w_[i] = std::exp(log_w_[i] - max_log);
    sum += w_[i];
  }
  for (std::size_t i = 0; i < n_; ++i) w_[i] /= sum;
  out.log_mean_likelihood = max_log + std::log(sum);  // the prior weights summed to one
  last_beams_ = out.beams_used;
  if (!fit_started_) {
    fit_slow_ = fit_fast_ = fit;
    fit_started_ = true;
  } else {
    fit_slow_ += params_.alpha_slow * (fit - fit_slow_);
    fit_fast_ += params_.alpha_fast * (fit - fit_fast_);
  }
  out.effective_sample_size = effective_sample_size();
  return out;
}

// The log evidence of the particles that were not just injected, under the prior weights (still
// in w_): a fresh uniform batch fits badly by construction, and counting it would call for more
// injection, the spiral into randomness that AMCL avoids by forgetting its averages (and with
// them the kidnapping). All particles when every one was injected.
double ParticleFilter::recovery_fit(const double* log_lik) const {
  bool any_established = false;
  for (std::size_t i = 0; i < n_ && !any_established; ++i) any_established = injected_[i] == 0;
  double max_log = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n_; ++i) {
    if (any_established && injected_[i] != 0) continue;
    max_log = std::max(max_log, log_lik[i] + std::log(std::max(w_[i], 1e-300)));
  }
  double sum = 0.0, prior = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    if (any_established && injected_[i] != 0) continue;
    sum += std::exp(log_lik[i] + std::log(std::max(w_[i], 1e-300)) - max_log);
    prior += w_[i];
  }
  return max_log + std::log(sum / prior);
}

double ParticleFilter::injection_share() const {
  if (!fit_started_) return 0.0;
  return std::max(0.0, 1.0 - std::exp(fit_fast_ - fit_slow_) / params_.injection_ratio);
}

double ParticleFilter::effective_sample_size() const {
  double s2 = 0.0;
  for (std::size_t i = 0; i < n_; ++i) s2 += w_[i] * w_[i];
  return s2 > 0.0 ? 1.0 / s2 : 0.0;
}

double ParticleFilter::field_log_likelihood(const Particle& q, int beams) const {
  return field_log_likelihood(q, beams_.data(), end_weight_.data(), beams);
}

double ParticleFilter::field_log_likelihood(const Particle& q, const Beam* b, const float* end_weight,
                                            int beams) const {
  return field_scores(q, b, end_weight, beams).scored;
}

ParticleFilter::FieldScores ParticleFilter::field_scores(const Particle& q, const Beam* b, const float* end_weight,
                                                         int beams) const {
  const float per_beam = static_cast<float>(params_.beams_effective / static_cast<double>(beams));
  const float inv_s = std::exp(-q.log_s);
  const float c = std::cos(q.yaw) * inv_s, s = std::sin(q.yaw) * inv_s;
  float rays = 0.0f, ends = 0.0f, skipped_ends = 0.0f;
  for (int k = 0; k < beams; ++k) {
    // Robot frame (forward, left) to cells: x along columns, y down the rows.
    const float ex = q.x + c * b[k].x_m - s * b[k].y_m;
    const float ey = q.y - (s * b[k].x_m + c * b[k].y_m);
    const std::ptrdiff_t e = field_.index_of(ex, ey);
    const std::ptrdiff_t m = field_.index_of(0.5f * (q.x + ex), 0.5f * (q.y + ey));
    const float end = e < 0 ? outside_end_log_ : end_log_lik_[static_cast<std::size_t>(e)];
    ends += end_weight[k] * end;
    skipped_ends += (1.0f - end_weight[k]) * end;
    rays += m < 0 ? outside_ray_log_ : ray_log_[static_cast<std::size_t>(m)];
  }
  double scored = static_cast<double>((rays + ends) * per_beam);
  if (!map_.is_free({static_cast<int>(std::floor(q.y)), static_cast<int>(std::floor(q.x))})) scored += outside_free_log_;
  return {scored, scored + static_cast<double>(skipped_ends * per_beam)};
}

// Which returns no particle of a weighted sample explains (AMCL's beam skipping): the sample is
// systematic over the weights with a fixed offset, so it draws no random number.
int ParticleFilter::decide_beam_skips(int beams) {
  const auto b = static_cast<std::size_t>(beams);
  std::fill_n(end_weight_.begin(), b, 1.0f);
  if (params_.beam_skip_threshold <= 0.0 || n_ == 0) return 0;
  std::fill_n(beam_explained_.begin(), b, 0);
  const auto sample = static_cast<std::size_t>(params_.beam_skip_sample);
  const double step = 1.0 / static_cast<double>(sample);
  double cumulative = w_[0];
  std::size_t src = 0;
  for (std::size_t j = 0; j < sample; ++j) {
    const double u = (static_cast<double>(j) + 0.5) * step;
    while (u > cumulative && src + 1 < n_) cumulative += w_[++src];
    const float inv_s = std::exp(-log_s_[src]);
    const float c = std::cos(yaw_[src]) * inv_s, s = std::sin(yaw_[src]) * inv_s;
    for (std::size_t k = 0; k < b; ++k) {
      const float ex = x_[src] + c * beams_[k].x_m - s * beams_[k].y_m;
      const float ey = y_[src] - (s * beams_[k].x_m + c * beams_[k].y_m);
      const std::ptrdiff_t e = field_.index_of(ex, ey);
      const float end = e < 0 ? outside_end_log_ : end_log_lik_[static_cast<std::size_t>(e)];
      beam_explained_[k] += end >= explained_end_log_ ? 1 : 0;
    }
  }
  const double need = params_.beam_skip_threshold * static_cast<double>(sample);
  std::size_t skipped = 0;
  for (std::size_t k = 0; k < b; ++k) skipped += static_cast<double>(beam_explained_[k]) < need ? 1 : 0;
  if (static_cast<double>(skipped) > params_.beam_skip_max_fraction * static_cast<double>(b)) return 0;
  for (std::size_t k = 0; k < b; ++k) end_weight_[k] = static_cast<double>(beam_explained_[k]) < need ? 0.0f : 1.0f;
  return static_cast<int>(skipped);
}

void ParticleFilter::weigh_field_range(std::size_t begin, std::size_t end, int beams) {
  for (std::size_t i = begin; i < end; ++i) {
    const FieldScores f = field_scores(Particle{x_[i], y_[i], yaw_[i], log_s_[i]}, beams_.data(), end_weight_.data(), beams);
    log_w_[i] = f.scored;
    log_all_[i] = f.all;
  }
}

void ParticleFilter::measure_likelihood_field(int beams) {
  if (pool_ == nullptr) {
    weigh_field_range(0, n_, beams);
    return;
  }
  struct Job {
    ParticleFilter* pf;
    int beams;
  } job{this, beams};
  pool_->run(
      n_, [](void* c, std::size_t b, std::size_t e) { static_cast<Job*>(c)->pf->weigh_field_range(b, e, static_cast<Job*>(c)->beams); },
      &job);
}

void ParticleFilter::measure_patch(const Scan& scan) {
  scan_to_local_occupancy(scan, ScanOccupancyParams{}, patch_grid_);
  if (pool_ == nullptr) {
    weigh_patch_range(0, n_);
    return;
  }
  pool_->run(n_, [](void* c, std::size_t b, std::size_t e) { static_cast<ParticleFilter*>(c)->weigh_patch_range(b, e); }, this);
}

void ParticleFilter::weigh_patch_range(std::size_t begin, std::size_t end) {
  const double inv_two_sigma2 = 1.0 / (2.0 * params_.patch_sigma * params_.patch_sigma);
  const float inv_px = static_cast<float>(1.0 / patch_grid_.m_per_px());
  const float half = 0.5f * static_cast<float>(patch_grid_.size_px());
  const int side = patch_grid_.size_px();
  const auto& grid = patch_grid_.data();
  for (std::size_t i = begin; i < end; ++i) {
    const float s_m = std::exp(log_s_[i]);
    const float c = std::cos(yaw_[i]), s = std::sin(yaw_[i]);
    const float px = x_[i], py = y_[i];
    float err = 0.0f;
    int count = 0;
    for (const float u : patch_offsets_) {      // forward, cells
      for (const float v : patch_offsets_) {    // left, cells
        const int gc = static_cast<int>(std::floor(half + u * s_m * inv_px));
        const int gr = static_cast<int>(std::floor(half - v * s_m * inv_px));
        if (gr < 0 || gc < 0 || gr >= side || gc >= side) continue;
        const float seen = grid[static_cast<std::size_t>(gr) * static_cast<std::size_t>(side) + static_cast<std::size_t>(gc)];
        const float mx = px + c * u - s * v;
        const float my = py - (s * u + c * v);
        const float drawn = map_.is_free({static_cast<int>(std::floor(my)), static_cast<int>(std::floor(mx))}) ? 1.0f : 0.0f;
        err += (seen - drawn) * (seen - drawn);
        ++count;
      }
    }
    double log_lik = count > 0 ? -(static_cast<double>(err) / count) * inv_two_sigma2 : 0.0;
    if (!map_.is_free({static_cast<int>(std::floor(py)), static_cast<int>(std::floor(px))})) log_lik += outside_free_log_;
    log_w_[i] = log_lik;
  }
}

std::size_t ParticleFilter::kld_bound(std::size_t bins) const {
  if (bins <= 1) return params_.min_particles;
  const double k1 = static_cast<double>(bins - 1);
  const double a = 2.0 / (9.0 * k1);
  const double t = 1.0 - a + std::sqrt(a) * params_.kld_z;
  const double n = k1 / (2.0 * params_.kld_epsilon) * t * t * t;
  return static_cast<std::size_t>(std::clamp(std::ceil(n), static_cast<double>(params_.min_particles),
                                             static_cast<double>(params_.max_particles)));
}

// The number of (x, y, yaw, scale) bins that hold weight worth a particle of the largest set
// (Fox's KLD sampling counts the bins the new sample falls in; these are the ones it can).
std::size_t ParticleFilter::kld_bins() {
  std::fill(kld_keys_.begin(), kld_keys_.end(), kEmptyKey);
  std::fill(kld_mass_.begin(), kld_mass_.end(), 0.0);
  const std::size_t mask = kld_keys_.size() - 1;
  const double inv_cells = 1.0 / params_.kld_bin_cells, inv_yaw = 1.0 / params_.kld_bin_yaw_rad,
               inv_ls = 1.0 / params_.kld_bin_log_scale;
  const double worth = 1.0 / static_cast<double>(params_.max_particles);
  std::size_t bins = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    const auto bx = static_cast<std::int64_t>(std::floor(x_[i] * inv_cells));
    const auto by = static_cast<std::int64_t>(std::floor(y_[i] * inv_cells));
    const auto ba = static_cast<std::int64_t>(std::floor((yaw_[i] + kPi) * inv_yaw));
    const auto bs = static_cast<std::int64_t>(std::floor(log_s_[i] * inv_ls));
    const std::uint64_t key = (static_cast<std::uint64_t>(bx & 0xffff) << 48) |
                              (static_cast<std::uint64_t>(by & 0xffff) << 32) |
                              (static_cast<std::uint64_t>(ba & 0xffff) << 16) | static_cast<std::uint64_t>(bs & 0xffff);
    std::size_t h = mix(key) & mask;
    while (kld_keys_[h] != kEmptyKey && kld_keys_[h] != key) h = (h + 1) & mask;
    kld_keys_[h] = key;
    const double before = kld_mass_[h];
    kld_mass_[h] += w_[i];
    if (before < worth && kld_mass_[h] >= worth) ++bins;
  }
  return bins;
}

ResampleResult ParticleFilter::resample(bool force) {
  ResampleResult out;
  out.particles = n_;
  // Augmented MCL: as many uniform particles as the short-term likelihood has fallen below the
  // long-term one (Probabilistic Robotics table 8.3). A kidnapped robot's particles all fit
  // badly, and alike, so their effective sample size stays high: a due injection resamples too.
  const double p_inject = injection_share();
  const bool degenerate = effective_sample_size() < params_.resample_ess_fraction * static_cast<double>(n_);
  if (!force && !degenerate && p_inject * static_cast<double>(n_) < 1.0) return out;
  out.resampled = true;
  out.kld_bins = kld_bins();
  // Fox's bound counts the bins of the new set; uniform particles land in bins of their own
  // almost always, so p_inject * m of them add as many bins: m = bound(bins + p_inject * m),
  // solved by iterating (it grows to max_particles quickly when many are due).
  std::size_t m = kld_bound(out.kld_bins);
  for (int k = 0; k < 16 && p_inject > 0.0; ++k) {
    const std::size_t next = kld_bound(out.kld_bins + static_cast<std::size_t>(p_inject * static_cast<double>(m)));
    if (next == m) break;
    m = next;
  }
  const auto inject = static_cast<std::size_t>(
      std::floor(std::min(p_inject, params_.max_injection_fraction) * static_cast<double>(m)));
  const std::size_t kept = m - inject;

  // Low-variance (systematic) resampling of `kept` particles.
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<float> g(0.0f, 1.0f);
  const double step = 1.0 / static_cast<double>(std::max<std::size_t>(kept, 1));
  double u = unit(rng_) * step;
  double cumulative = w_[0];
  std::size_t src = 0;
  const double lo = std::log(params_.scale_min_m_per_cell), hi = std::log(params_.scale_max_m_per_cell);
  for (std::size_t j = 0; j < kept; ++j, u += step) {
    while (u > cumulative && src + 1 < n_) cumulative += w_[++src];
    nx_[j] = static_cast<float>(x_[src] + params_.roughen_cells * g(rng_));
    ny_[j] = static_cast<float>(y_[src] + params_.roughen_cells * g(rng_));
    nyaw_[j] = static_cast<float>(wrap_angle_rad(yaw_[src] + params_.roughen_yaw_rad * g(rng_)));
    nlog_s_[j] = static_cast<float>(std::clamp(log_s_[src] + params_.roughen_log_scale * g(rng_), lo, hi));
    ninjected_[j] = 0;
  }
  swap_in_targets();
  for (std::size_t j = kept; j < m; ++j) {
    draw_injected(j);
    injected_[j] = 1;
  }
  n_ = m;
  std::fill_n(w_.begin(), n_, 1.0 / static_cast<double>(n_));
  // AMCL starts both averages again after an injection; kept here, the long-term average remembers
  // how well scans fitted while localized, so injection goes on until the fit comes back (or
  // w_slow forgets, over some 1 / alpha_slow updates), not only once.
  out.particles = n_;
  out.injected = inject;
  return out;
}

// The resampling targets (nx_ ...) become the particles; the old arrays the next targets.
void ParticleFilter::swap_in_targets() {
  x_.swap(nx_);
  y_.swap(ny_);
  yaw_.swap(nyaw_);
  log_s_.swap(nlog_s_);
  injected_.swap(ninjected_);
}

ParticleEstimate ParticleFilter::estimate() const {
  const int sectors = params_.cluster_yaw_sectors;
  const auto bin_of = [&](std::size_t i) -> std::size_t {
    const int r = std::clamp(static_cast<int>(std::floor(y_[i])), 0, map_.rows() - 1) / cluster_block_;
    const int c = std::clamp(static_cast<int>(std::floor(x_[i])), 0, map_.cols() - 1) / cluster_block_;
    int a = static_cast<int>(std::floor((yaw_[i] + kPi) / (2.0 * kPi) * sectors));
    a = ((a % sectors) + sectors) % sectors;
    return (static_cast<std::size_t>(r) * static_cast<std::size_t>(cluster_cols_) + static_cast<std::size_t>(c)) *
               static_cast<std::size_t>(sectors) +
           static_cast<std::size_t>(a);
  };
  // The particles a resample just injected have not been weighed yet: they would count as much
  // as the rest and blur the cluster they join. They are left out while others exist.
  std::uint8_t skip = 0;
  for (std::size_t i = 0; i < n_ && skip == 0; ++i) skip = injected_[i] == 0 ? 1 : 0;
  // Bins holding particles get a slot each; slots join clusters through neighbouring bins.
  std::size_t slots = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    particle_slot_[i] = -1;
    if (skip != 0 && injected_[i] != 0) continue;
    const std::size_t b = bin_of(i);
    if (bin_slot_[b] < 0) {
      bin_slot_[b] = static_cast<std::int32_t>(slots);
      slot_bin_[slots] = static_cast<std::int32_t>(b);
      slot_mass_[slots] = 0.0;
      slot_cluster_[slots] = -1;
      ++slots;
    }
    const auto slot = static_cast<std::size_t>(bin_slot_[b]);
    particle_slot_[i] = static_cast<std::int32_t>(slot);
    slot_mass_[slot] += w_[i];
  }
  int clusters = 0;
  for (std::size_t s0 = 0; s0 < slots; ++s0) {
    if (slot_cluster_[s0] >= 0) continue;
    const int id = clusters++;
    cluster_mass_[static_cast<std::size_t>(id)] = 0.0;
    std::size_t head = 0, tail = 0;
    queue_[tail++] = static_cast<std::int32_t>(s0);
    slot_cluster_[s0] = id;
    while (head < tail) {
      const auto slot = static_cast<std::size_t>(queue_[head++]);
      cluster_mass_[static_cast<std::size_t>(id)] += slot_mass_[slot];
      const auto b = static_cast<std::size_t>(slot_bin_[slot]);
      const int a = static_cast<int>(b % static_cast<std::size_t>(sectors));
      const std::size_t cell = b / static_cast<std::size_t>(sectors);
      const int r = static_cast<int>(cell / static_cast<std::size_t>(cluster_cols_));
      const int c = static_cast<int>(cell % static_cast<std::size_t>(cluster_cols_));
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const int nr = r + dr, nc = c + dc;
          if (nr < 0 || nc < 0 || nr >= cluster_rows_ || nc >= cluster_cols_) continue;
          for (int da = -1; da <= 1; ++da) {
            const int na = ((a + da) % sectors + sectors) % sectors;
            const std::size_t nb = (static_cast<std::size_t>(nr) * static_cast<std::size_t>(cluster_cols_) +
                                    static_cast<std::size_t>(nc)) *
                                       static_cast<std::size_t>(sectors) +
                                   static_cast<std::size_t>(na);
            const std::int32_t ns = bin_slot_[nb];
            if (ns < 0 || slot_cluster_[static_cast<std::size_t>(ns)] >= 0) continue;
            slot_cluster_[static_cast<std::size_t>(ns)] = id;
            queue_[tail++] = ns;
          }
        }
      }
    }
  }
  ParticleEstimate out;
  out.clusters = clusters;
  int best = 0;
  for (int k = 1; k < clusters; ++k)
    if (cluster_mass_[static_cast<std::size_t>(k)] > cluster_mass_[static_cast<std::size_t>(best)]) best = k;
  for (int k = 0; k < clusters; ++k)
    if (k != best) out.second_mass = std::max(out.second_mass, cluster_mass_[static_cast<std::size_t>(k)]);

  // The best cluster's weighted moments (positions relative to its first particle, so that the
  // variance of large coordinates loses no precision).
  double m = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0, sc = 0.0, ss = 0.0, sl = 0.0, sll = 0.0;
  double ox = 0.0, oy = 0.0;
  bool origin = false;
  std::size_t count = 0;
  double total = 0.0;
  for (int k = 0; k < clusters; ++k) total += cluster_mass_[static_cast<std::size_t>(k)];
  if (total <= 0.0) total = 1.0;
  out.second_mass /= total;
  for (std::size_t i = 0; i < n_; ++i) {
    if (particle_slot_[i] < 0 || slot_cluster_[static_cast<std::size_t>(particle_slot_[i])] != best) continue;
    if (!origin) {
      ox = x_[i];
      oy = y_[i];
      origin = true;
    }
    const double w = w_[i], dx = x_[i] - ox, dy = y_[i] - oy, l = log_s_[i];
    m += w;
    sx += w * dx;
    sy += w * dy;
    sxx += w * dx * dx;
    sxy += w * dx * dy;
    syy += w * dy * dy;
    sc += w * std::cos(yaw_[i]);
    ss += w * std::sin(yaw_[i]);
    sl += w * l;
    sll += w * l * l;
    ++count;
  }
  for (std::size_t s = 0; s < slots; ++s) bin_slot_[static_cast<std::size_t>(slot_bin_[s])] = -1;
  if (m <= 0.0) return out;
  ParticleCluster& cl = out.best;
  cl.mass = m / total;
  cl.particles = count;
  const double mx = sx / m, my = sy / m;
  cl.x_cells = ox + mx;
  cl.y_cells = oy + my;
  cl.cov_xx = std::max(0.0, sxx / m - mx * mx);
  cl.cov_yy = std::max(0.0, syy / m - my * my);
  cl.cov_xy = sxy / m - mx * my;
  const double tr = cl.cov_xx + cl.cov_yy;
  const double det = cl.cov_xx * cl.cov_yy - cl.cov_xy * cl.cov_xy;
  cl.position_std_cells = std::sqrt(std::max(0.0, 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det))));
  cl.yaw_rad = std::atan2(ss, sc);
  const double resultant = std::min(1.0, std::hypot(sc, ss) / m);
  cl.yaw_std_rad = resultant > 0.0 ? std::sqrt(-2.0 * std::log(resultant)) : kPi;
  const double ml = sl / m;
  cl.scale_m_per_cell = std::exp(ml);
  cl.scale_log_std = std::sqrt(std::max(0.0, sll / m - ml * ml));
  out.confident = cl.mass >= params_.confident_mass &&
                  cl.position_std_cells <= params_.confident_position_std_cells &&
                  cl.yaw_std_rad <= params_.confident_yaw_std_rad && out.second_mass <= params_.confident_second_mass &&
                  !(fit_started_ && fit_fast_ < fit_slow_ - params_.lost_fit_nats);
  return out;
}

}  // namespace cmn
