#pragma once
// Continuous CMN's localizer (seed §3.3, issue 12): a particle filter over the robot's pose on
// the coarse map, (x, y, yaw) in cell units, and over the map's scale (metres per cell), which a
// sketch does not give.
//
// Frame: x along columns, y along rows (downwards), so the robot is in cell (floor(y), floor(x));
// yaw 0 = east (+col), counter-clockwise positive, so north (-row) is yaw pi/2 and the heading
// vector in (x, y) is (cos yaw, -sin yaw). Each particle carries log(metres per cell).
//
// One update: predict(odometry delta) -> measure(scan) -> resample() (the last only when the
// weights have degenerated; it also sets the particle count, KLD-adaptively, and injects uniform
// particles when the short-term likelihood falls below the long-term one, Augmented MCL).
// estimate() clusters the particles and reports the heaviest cluster.
//
// Storage is one array per field (SoA), sized for max_particles at construction: after the
// constructor no call allocates. Not thread-safe: one owner calls everything.

#include <cstddef>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "estimators/coarse_map.hpp"
#include "estimators/local_occupancy.hpp"
#include "estimators/parallel_for.hpp"
#include "estimators/pose.hpp"
#include "estimators/scan.hpp"
#include "estimators/signed_distance_field.hpp"

namespace cmn {

enum class ParticleMeasurement : std::uint8_t {
  // Beam ends against the map's signed distance field (a likelihood field with the coarse map's
  // wall quantisation as its sigma), and the middle of each ray in free space.
  kLikelihoodField,
  // The thesis's measurement: the local occupancy compared with the map, point by point, over a
  // patch around the particle (mean squared error).
  kPatchMse,
};

inline constexpr int kMaxRivalCandidates = 64;

struct ParticleFilterParams {
  // Particle counts: the filter starts with initial_particles and KLD sampling keeps the count
  // in [min_particles, max_particles] afterwards. A start with no pose and no scale needs many:
  // the right (pose, scale) basin is narrow, and a wrong scale's basin is wider (a scan shrunk
  // onto a smaller room fits loosely at many poses), so too few particles settle there. On an
  // 11 x 14 cell room with the scale in 0.2-1.0 m, 20,000 found the truth in 2 of 5 starts,
  // 100,000 in 4 of 5 (tests/estimators/particle_filter_test.cpp). KLD sampling brings the count
  // down to hundreds once the particles agree.
  std::size_t min_particles = 500;
  std::size_t max_particles = 100000;
  std::size_t initial_particles = 100000;

  // The map's scale prior, metres per cell: log-uniform over [min, max] (a hint is min = max,
  // or a narrow range around it). Per-particle log-scale noise per metre driven lets the
  // estimate drift where a sketch's proportions change.
  double scale_min_m_per_cell = 0.2;
  double scale_max_m_per_cell = 1.0;
  double scale_drift_per_sqrt_m = 0.02;  // std of log scale after 1 m of travel

  // Odometry noise, AMCL's diff model (odom_alpha1..4): the std of the first turn is
  // sqrt(alpha1 rot1^2 + alpha2 trans^2), of the drive sqrt(alpha3 trans^2 + alpha4 (rot1^2 +
  // rot2^2)), of the second turn as the first with rot2. Each >= 0.
  double alpha1 = 0.2;
  double alpha2 = 0.2;
  double alpha3 = 0.2;
  double alpha4 = 0.2;

  ParticleMeasurement measurement = ParticleMeasurement::kLikelihoodField;
  int max_beams = 60;                 // beams used per scan, evenly spread over the valid ones
  double hit_sigma_cells = 0.5;       // a coarse wall is anywhere within its cell
  // A return up to this deep inside a drawn wall scores as one on its face. A coarse map draws a
  // cell as wall when any of it is (cmn-sim: 10% of its area), so the real face may lie almost a
  // cell behind the drawn one: on aws_bookstore (cmn-sim --seed 49) a shelf beside the robot was
  // 0.88 cells inside its drawn cell, and scoring those returns as 0.88 cells off cost the truth
  // 4 nats per scan against a wrong place (docs/accuracy.md §6).
  double wall_depth_cells = 1.0;
  // Floor of one beam's likelihood: a return the map cannot explain (a table leg, a chair: a
  // coarse map draws none of them). At 0.05 each such return cost 3 nats, and where legs crowd
  // (aws_bookstore's tables) a wrong place that explained them won; 0.2 (1.6 nats) took 50
  // trials there from 90% to 94% success, same on aws_small_house and nav2_depot (100%).
  double z_rand = 0.2;
  double blocked_ray_factor = 0.2;    // a ray whose middle is more than half a cell inside a wall
  double beams_effective = 12.0;      // what one scan counts as, in independent beams (> 0)
  // Beam skipping (AMCL's do_beamskip), likelihood field only: a return whose end is within
  // beam_skip_cells of a drawn wall (after wall_depth_cells) for fewer than beam_skip_threshold of
  // the particles (a weighted sample of beam_skip_sample) is clutter the map does not draw, and
  // its end is not scored (its ray still is). Skipping happens only while at most
  // beam_skip_max_fraction of the beams are unexplained: more is a pose that no longer fits, a
  // kidnapping, whose evidence must count. On aws_bookstore the robot among table legs lost 5
  // nats of fit at the truth, injection followed, and a wrong place that explained the legs won
  // (cmn-sim --seed 135). 0 threshold: no skipping.
  double beam_skip_cells = 1.0;
  double beam_skip_threshold = 0.3;
  double beam_skip_max_fraction = 0.34;
  int beam_skip_sample = 256;
  double outside_free_factor = 1e-3;  // a particle standing on a cell that is not free
  int patch_cells = 5;                // kPatchMse: side of the compared patch, cells (odd)
  int patch_samples_per_cell = 2;     // kPatchMse: points compared per cell side
  double patch_sigma = 0.25;          // kPatchMse: likelihood exp(-mse / (2 sigma^2))

  // Resampling.
  double resample_ess_fraction = 0.5;  // resample when the effective sample size falls below
  double kld_epsilon = 0.05;
  double kld_z = 2.33;                 // upper 0.99 quantile
  double kld_bin_cells = 0.5;
  double kld_bin_yaw_rad = 0.1745;     // 10 degrees
  double kld_bin_log_scale = 0.1;
  // Augmented MCL's long- and short-term averages of the scan's fit, here of its log evidence
  // (MeasureResult::log_mean_likelihood), not of the evidence itself. AMCL's averages of the
  // evidence are ruled by the best scans and remember the first, poor ones: on wrs20_arena
  // w_fast / w_slow stood at 30-40 while tracking, and a kidnapping that cut the evidence by
  // e^15-e^30 injected nothing for 40 updates (cmn-sim --trace, seed 1 and 3, kidnap at 50).
  // In log space one such scan moves the short-term average by alpha_fast x 15-30 nats.
  double alpha_slow = 0.05;
  double alpha_fast = 0.3;
  // Inject 1 - exp(fit_fast - fit_slow) / injection_ratio of a resample (AMCL's rule is ratio
  // 1): a scan that fits half as well as usual is where the map says less, not a kidnapping.
  double injection_ratio = 0.5;
  // While the short-term fit is more than this below the long-term one the estimate is not
  // confident: a tight cluster where the scans stopped fitting is a lost pose. Injection starts
  // at a drop of ln 2; the fit wanders by up to 0.7 nats while tracking on an 11 x 14 cell room.
  double lost_fit_nats = 2.0;
  // At most this share of a resample is injected: the prior a fall in the fit gives a kidnapping.
  // At 0.5 an injected place that fitted a little better than the truth won on aws_small_house
  // (cmn-sim --goals 5 --seed 4: the fit fell from -6 to -8.6 nats at the truth, and the rival
  // injected there took the mass 13 steps later); 10 trials x 5 goals completed 8 / 9 / 8 of 10 at
  // 0.5 / 0.2 / 0.1, kidnap recovery the same at all three (50 trials, wrs20_arena, the house).
  double max_injection_fraction = 0.2;
  int injection_candidates = 8;        // an injected particle is the best of this many uniform draws

  // Global seeding (seed_from_scan): the first scan is scored at every pose of a grid over the
  // free cells (seed_per_cell_side^2 positions per cell, seed_yaw_steps headings, the scale
  // prior in steps of seed_log_scale_step), and the particles are drawn from it, tempered by
  // seed_temper (the grid is coarser than a particle: the truth may sit between its poses), so
  // that no plausible place is missed by the random draw of a uniform start. On aws_bookstore
  // (50 trials, cmn-sim --navigator continuous, z_rand 0.05) it took success from 84% to 90% and false
  // arrivals from 2% to 0%. A grid larger than seed_max_poses is coarsened (fewer positions per
  // cell, then fewer headings and scales in turn). 0 positions per cell: a uniform start.
  int seed_per_cell_side = 2;
  int seed_yaw_steps = 72;
  double seed_log_scale_step = 0.1;
  double seed_temper = 0.5;
  std::size_t seed_max_poses = 4'000'000;

  double roughen_cells = 0.02;         // jitter after a resample (std)
  double roughen_yaw_rad = 0.01;
  double roughen_log_scale = 0.005;

  // Clustering for estimate(): particles in neighbouring (cell, yaw sector) bins form a cluster.
  int cluster_yaw_sectors = 12;
  double confident_mass = 0.8;             // the heaviest cluster's share of the weight
  double confident_position_std_cells = 0.5;
  double confident_yaw_std_rad = 0.1745;
  double confident_second_mass = 0.1;      // no other cluster above this share

  // The check of rivals before an arrival (check_rivals). A particle set that settled on a wrong
  // place early keeps no particle at the true one, so the clustering cannot see the rival the
  // data favour: on aws_bookstore 14% of trials arrived at a wrong place while "confident"
  // (docs/accuracy.md §6). The check scores the last rival_window_scans scans, placed by
  // odometry, at every pose of the seeding grid, refines the best poses away from the estimate
  // and the estimate itself, and calls the estimate contested when a rival fits the window better
  // by more than rival_margin_nats + rival_margin_per_misfit x (the estimate's misfit, minus its
  // log likelihood). 0 scans: no check.
  int rival_window_scans = 8;
  double rival_window_spacing_m = 0.3;     // a scan joins the window this far from the last one
  double rival_window_spacing_rad = 0.5;   // ... or turned this much
  int rival_beams_per_scan = 24;
  double rival_margin_nats = 0.0;  // negative: a rival nearly as good contests too
  // Where the window fits the estimate badly (clutter the map does not draw, odometry drifting
  // over the window) two places' fits differ by more noise. On aws_bookstore (scale given, 50
  // trials) right estimates fitted the window at -20 to -45 nats and a rival fitted 0.3-8 nats
  // better in 14 of 63 checks; the one wrong estimate caught on nav2_depot fitted at -0.85, its
  // rival 0.83 nats better.
  double rival_margin_per_misfit = 0.25;
  double rival_distinct_cells = 1.5;       // a rival is this far from the estimate ...
  double rival_distinct_yaw_rad = 0.5236;  // ... or turned this much from it (30 degrees)
  // Rivals are sought within this factor of the estimate's scale. A scan laid on the map at a
  // much larger scale fits loosely, its clutter inside the fatter walls: on nav2_depot with the
  // scale unknown (50 trials) 75 of 116 checks found such a rival, at 1.5-2.5 times the
  // estimate's scale, against an estimate that was right; the one wrong estimate was 1.2 times
  // the truth's scale. The filter's own scale estimate is within 10% in every success there.
  double rival_scale_ratio = 1.3;
  int rival_candidates = 8;                // grid poses refined as rivals
  // A contested estimate: the particles are resampled and this share of them is drawn from the
  // window's grid likelihood (tempered by seed_temper), at least rival_reseed_particles in all.
  // The window is short and can be wrong where the filter's longer memory is right: on
  // nav2_warehouse (cmn-sim --seed 37) a right estimate was contested twice, and at 0.5 the drawn
  // half took the filter to the wrong aisle, which then arrived; at 0.1 both that trial and the
  // wrong estimate caught on nav2_depot (--seed 32, scale unknown) end at the goal. At 0 the
  // depot one is never corrected and arrives wrong after 93 checks.
  double rival_reseed_fraction = 0.1;
  std::size_t rival_reseed_particles = 2000;

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct ParticleCluster {
  double mass = 0.0;       // share of the total weight, 0..1
  double x_cells = 0.0;    // weighted mean
  double y_cells = 0.0;
  double yaw_rad = 0.0;    // circular mean
  double position_std_cells = 0.0;  // sqrt of the largest eigenvalue of the (x, y) covariance
  double yaw_std_rad = 0.0;         // circular standard deviation
  double cov_xx = 0.0, cov_xy = 0.0, cov_yy = 0.0;  // cells^2
  double scale_m_per_cell = 0.0;    // exp of the weighted mean log scale
  double scale_log_std = 0.0;
  std::size_t particles = 0;
};

struct ParticleEstimate {
  ParticleCluster best;
  double second_mass = 0.0;  // the next heaviest cluster's share (0 if there is one cluster)
  int clusters = 0;
  // The best cluster holds the mass, is tight, has no rival, and the scans fit about as well as
  // they have been fitting (ParticleFilterParams::lost_fit_nats).
  bool confident = false;
  CellIndex cell() const;
};

struct RivalCheck {
  bool checked = false;    // false: no window yet, no seeding grid, or the check is off
  bool contested = false;  // a rival fits the window better than the estimate, by the margin
  double estimate_log = 0.0;  // the window's log likelihood at the refined estimate
  double rival_log = 0.0;     // ... at the best refined rival (-inf when none was distinct)
  double rival_x_cells = 0.0, rival_y_cells = 0.0, rival_yaw_rad = 0.0, rival_scale_m_per_cell = 0.0;
  int scans = 0;              // in the window
  std::size_t reseeded = 0;   // particles drawn from the window's grid likelihood
};

struct MeasureResult {
  int beams_used = 0;
  int beams_skipped = 0;  // of beams_used, whose ends were not scored (beam skipping)
  double log_mean_likelihood = 0.0;  // log of the weight-averaged likelihood (the evidence)
  double effective_sample_size = 0.0;
};

struct ResampleResult {
  bool resampled = false;
  std::size_t particles = 0;  // the count afterwards
  std::size_t injected = 0;   // uniform particles among them (Augmented MCL)
  std::size_t kld_bins = 0;
};

class ParticleFilter {
 public:
  // Throws std::invalid_argument on bad params or a map with no free cell.
  ParticleFilter(const CoarseMap& map, const ParticleFilterParams& params, std::uint64_t seed);

  // initial_particles spread uniformly over the free cells, all yaws, the scale prior.
  void reset_uniform();
  // Every particle at the pose (cells, rad) and scale, with the given spreads (std).
  void reset_gaussian(double x_cells, double y_cells, double yaw_rad, double scale_m_per_cell,
                      double position_std_cells, double yaw_std_rad, double log_scale_std);

  // Global localization from one scan (ParticleFilterParams::seed_per_cell_side): particles
  // drawn from the grid's tempered likelihood, equal weights; the fit averages start at the
  // grid's evidence. A scan with no valid return, or seeding off, is reset_uniform() (beams_used
  // 0 for the former). Costs one likelihood per grid pose, spread over the parallel pool.
  MeasureResult seed_from_scan(const Scan& scan);
  // The seeding grid as planned for this map: positions per cell side, headings, scales, poses.
  struct SeedGrid {
    int per_cell_side = 0;
    int yaw_steps = 0;
    int scale_steps = 0;
    std::size_t poses = 0;
  };
  const SeedGrid& seed_grid() const { return seed_grid_; }

  // Moves every particle by an odometry delta (robot frame, metres and radians) with noise.
  void predict(const Pose2& odom_delta);
  // Weights the particles by the scan. A scan with no valid return changes nothing (beams_used 0).
  MeasureResult measure(const Scan& scan);
  // Resamples when the effective sample size is below resample_ess_fraction (or `force`).
  ResampleResult resample(bool force = false);

  ParticleEstimate estimate() const;

  // The window of recent scans that check_rivals scores: `scan` taken at `odometry` (the base's
  // odometry frame). It replaces the newest entry until the robot has moved
  // rival_window_spacing_m or turned rival_window_spacing_rad from the one before, so the
  // window holds the latest scan and older ones spread along the way. Allocation-free.
  void remember_scan(const Scan& scan, const Pose2& odometry);
  void forget_scans() { window_count_ = 0; }
  // Is there a place other than `estimate` that explains the window better (by the margin)?
  // `odometry` is the base's odometry at the estimate (the newest scan's, normally). When
  // contested and `reseed`, the particles are resampled and a share replaced by draws from the
  // window's grid likelihood, so the filter weighs the rivals with the scans to come. Costs one
  // window likelihood per grid pose in the scale band (0.85 s for the 1M poses of a 128 x 128
  // cell map with the scale known), spread over the parallel pool: not for every update.
  RivalCheck check_rivals(const ParticleEstimate& estimate, const Pose2& odometry, bool reseed);

  // The likelihood field's log likelihood of `scan` at one pose (what a particle there would
  // score, before its prior weight): for traces that compare the truth with the estimate.
  // Allocates; not for the update path. 0 when the scan has no valid return.
  double scan_log_likelihood(const Scan& scan, double x_cells, double y_cells, double yaw_rad,
                             double scale_m_per_cell) const;

  // Spread measure()'s per-particle work over `pool` (nullptr: on the calling thread). The
  // results are the same whatever the pool: the measurement draws no random number and each
  // particle's weight is its own. `pool` must outlive its use here.
  void set_parallel(ParallelFor* pool) { pool_ = pool; }

  std::size_t size() const { return n_; }
  const ParticleFilterParams& params() const { return params_; }
  const CoarseMap& map() const { return map_; }
  std::span<const float> x_cells() const { return {x_.data(), n_}; }
  std::span<const float> y_cells() const { return {y_.data(), n_}; }
  std::span<const float> yaw_rad() const { return {yaw_.data(), n_}; }
  std::span<const float> log_scale() const { return {log_s_.data(), n_}; }
  std::span<const double> weights() const { return {w_.data(), n_}; }  // normalised
  double effective_sample_size() const;
  // The long- and short-term averages of the log evidence (nats; 0 before the first scan).
  double log_fit_slow() const { return fit_slow_; }
  double log_fit_fast() const { return fit_fast_; }
  // The share of the next resample Augmented MCL would inject (0 while the fit holds).
  double injection_share() const;

 private:
  struct Beam {
    float x_m, y_m;  // robot frame: x forward, y left
  };
  struct Particle {
    float x, y, yaw, log_s;
  };
  Particle uniform_particle();
  void draw_uniform(std::size_t i);
  void draw_injected(std::size_t i);
  double field_log_likelihood(const Particle& q, int beams) const;
  // end_weight: per beam, 1 to score its end, 0 to skip it.
  double field_log_likelihood(const Particle& q, const Beam* b, const float* end_weight, int beams) const;
  struct FieldScores {
    double scored;  // the skipped ends left out: the weight
    double all;     // every end: the recovery's fit
  };
  FieldScores field_scores(const Particle& q, const Beam* b, const float* end_weight, int beams) const;
  double recovery_fit(const double* log_lik) const;
  int decide_beam_skips(int beams);  // sets end_weight_; returns the beams skipped
  double clamp_log_scale(double ls) const;
  int prepare_beams(const Scan& scan);
  int prepare_beams(const Scan& scan, Beam* out) const;  // out: room for max_beams
  int prepare_beams(const Scan& scan, Beam* out, std::size_t most) const;
  // The seeding grid's pose `index` (the centre of its box) and the sampling of particles
  // [first, first + count) from the grid's weights in seed_log_ (summing to `total`).
  Particle grid_pose(std::size_t index) const;
  void draw_from_grid(std::size_t first, std::size_t count, double total);
  template <class Score>
  void score_grid(Score score);  // seed_log_[pose] = score(pose's particle), over the pool
  void place_window(const Pose2& odometry);  // window_rays_ in the frame of `odometry`
  double window_log_likelihood(const Particle& q) const;
  // Hill climb from q, log scale kept in [lo, hi]; returns its score.
  double refine_on_window(Particle& q, double log_scale_lo, double log_scale_hi) const;
  std::size_t reseed_from_window();
  void swap_in_targets();
  void measure_likelihood_field(int beams);
  void measure_patch(const Scan& scan);
  void weigh_field_range(std::size_t begin, std::size_t end, int beams);
  void weigh_patch_range(std::size_t begin, std::size_t end);
  void plan_seed_grid();
  std::size_t kld_bins();
  std::size_t kld_bound(std::size_t bins) const;

  CoarseMap map_;
  ParticleFilterParams params_;
  ParallelFor* pool_ = nullptr;
  SignedDistanceField field_;
  std::vector<float> end_log_lik_;  // per field sample: log likelihood of a beam ending there
  std::vector<float> ray_log_;      // per field sample: log factor of a ray's middle there
  float outside_end_log_ = 0.0f, outside_ray_log_ = 0.0f, outside_free_log_ = 0.0f;
  std::vector<std::int32_t> free_cells_;  // row-major indices of the free cells
  std::mt19937 rng_;  // 32-bit: the draws are floats

  std::size_t n_ = 0;
  std::vector<float> x_, y_, yaw_, log_s_;      // capacity max_particles
  std::vector<double> w_, log_w_, log_all_;  // log_all_: log likelihood with every end scored
  std::vector<std::uint8_t> injected_, ninjected_;  // 1: injected by the last resample
  int last_beams_ = 0;                              // beams_ holds the last scan's, for injection
  std::vector<float> nx_, ny_, nyaw_, nlog_s_;  // resampling targets, swapped in
  std::vector<Beam> beams_;                     // capacity max_beams
  std::vector<float> end_weight_, all_ends_;    // per beam: 1 scored, 0 skipped; all ones
  std::vector<int> beam_explained_;             // per beam: sampled particles it fits
  float explained_end_log_ = 0.0f;              // an end this likely or more is explained
  std::vector<float> patch_offsets_;            // kPatchMse: sample offsets along one side, cells
  LocalOccupancy patch_grid_;                   // kPatchMse: the scan's local occupancy
  std::vector<std::uint64_t> kld_keys_;         // open-addressing set, power-of-two size
  std::vector<double> kld_mass_;
  SeedGrid seed_grid_;
  std::vector<float> seed_log_;  // per grid pose: its log likelihood, then its tempered weight
  // check_rivals' window: a ring of rival_window_scans scans (beams and odometry), the newest
  // at window_head_ - 1, and the rays of all of them placed in the newest one's frame.
  struct WindowScan {
    Pose2 odometry;
    int beams = 0;
  };
  struct WindowRay {
    float ox, oy, ex, ey;  // origin and end, metres, frame of the pose checked
  };
  std::vector<WindowScan> window_;
  std::vector<Beam> window_beams_;  // rival_window_scans x rival_beams_per_scan
  int window_head_ = 0, window_count_ = 0;
  std::vector<WindowRay> window_rays_;
  std::vector<int> window_ray_count_;  // per placed scan, oldest first
  bool fit_started_ = false;
  double fit_slow_ = 0.0;
  double fit_fast_ = 0.0;
  // estimate()'s scratch, sized at construction (a cache: estimate() stays const).
  int cluster_block_ = 1;  // cells per cluster bin side (more than 1 only on huge maps)
  int cluster_rows_ = 0, cluster_cols_ = 0;
  mutable std::vector<std::int32_t> bin_slot_;  // per bin: its slot, -1 when no particle is in it
  mutable std::vector<std::int32_t> slot_bin_, slot_cluster_, particle_slot_, queue_;
  mutable std::vector<double> slot_mass_, cluster_mass_;
};

template <class Score>
void ParticleFilter::score_grid(Score score) {
  struct Job {
    ParticleFilter* pf;
    Score* score;
  } job{this, &score};
  const ParallelFor::Body range = [](void* c, std::size_t begin, std::size_t end) {
    auto* j = static_cast<Job*>(c);
    for (std::size_t i = begin; i < end; ++i) j->pf->seed_log_[i] = static_cast<float>((*j->score)(j->pf->grid_pose(i)));
  };
  if (pool_ == nullptr) {
    range(&job, 0, seed_grid_.poses);
  } else {
    pool_->run(seed_grid_.poses, range, &job);
  }
}

}  // namespace cmn
