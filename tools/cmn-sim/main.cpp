// cmn-sim: batch simulation of discrete CMN on real building maps, with success statistics.
// Exit codes (docs/DESIGN.md §6.1): 0 success, 2 bad input or usage, 1 anything else.

#include <CLI/CLI.hpp>
#include <Eigen/LU>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <mutex>
#include <thread>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/map_file.hpp"
#include "tools/cli_main.hpp"
#include "tools/cmn-sim/perception_render.hpp"
#include "tools/cmn-sim/render.hpp"
#include "tools/cmn-sim/trace.hpp"
#include "tools/cmn-sim/report.hpp"
#include "tools/cmn-sim/trial.hpp"

namespace {

using namespace cmn;
using namespace cmn::sim;
namespace fs = std::filesystem;

using cmn::tools::UsageError;

struct Options {
  fs::path world, coarse, registration, json, render, trace, render_perception;
  std::optional<double> cell_size_m;
  double occupied_fraction = cmn::DeriveParams{}.occupied_fraction;
  int trials = 100;
  std::uint64_t seed = 1;
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int budget = 0;
  int kidnap_at_step = 0;
  std::vector<int> goal;
  double pivot_noise_deg = 3.0;
  double odom_drift_deg = 0.5;
  double odom_distance_noise = 0.02;
  double heading_trim_max_deg = 16.0;  // PolicyParams::heading_trim_max_rad
  MotionMode motion = MotionMode::kPhysics;
  NavigatorKind navigator = NavigatorKind::kDiscrete;
  cmn::Perception perception = cmn::Perception::kLidar;
  double camera_height_m = 0.6;
  double continuous_period_s = 0.2;
  int filter_threads = 1;
  int goals = 1;
  double control_rate_hz = 100.0;
  bool quiet = false;
  bool scale_hint = false;
  std::vector<double> scale_range;  // MIN MAX metres per cell: the robot estimates the scale
  double scale_prior_m = 0.0;       // a rough hint inside the range (0: none)
  bool per_axis_scale = false;
  std::string markdown;  // print a markdown table row labelled with this name
};

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ea, eb;
  const fs::path ca = fs::canonical(a, ea), cb = fs::canonical(b, eb);
  return !ea && !eb && ca == cb;
}

// The continuous navigator's scale prior follows the discrete one's options (with_scale_of): the
// hint exactly, the range as a log-uniform prior, or else the assumed cell size.
void set_continuous(Scenario& sc, const Options& o, const ContinuousNavigatorParams& cnav) {
  sc.navigator = o.navigator;
  sc.cnav = cnav;
  sc.continuous_period_s = o.continuous_period_s;
  sc.filter_threads = o.filter_threads;
  if (o.filter_threads > 1 && o.navigator != NavigatorKind::kContinuous)
    throw UsageError("--filter-threads: the particle filter is --navigator continuous's");
  sc.goals = o.goals;
  if (o.goals > 1 && o.navigator != NavigatorKind::kContinuous)
    throw UsageError("--goals: goals in a row are for --navigator continuous");
  if (o.goals > 1 && o.kidnap_at_step > 0) throw UsageError("--goals: give it or --kidnap-at-step, not both");
  if (o.navigator != NavigatorKind::kContinuous) return;
  if (o.motion != MotionMode::kPhysics)
    throw UsageError("--navigator continuous: needs --motion physics (a twist has no discrete motion model)");
  const ContinuousNavigatorParams scaled = with_scale_of(sc.nav);  // as the daemon does
  sc.cnav.filter.scale_min_m_per_cell = scaled.filter.scale_min_m_per_cell;
  sc.cnav.filter.scale_max_m_per_cell = scaled.filter.scale_max_m_per_cell;
  try {
    sc.cnav.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--navigator continuous: ") + e.what());
  }
}

Scenario load_scenario(const Options& o, const SimParams& sim, const NavigatorParams& nav,
                       const ContinuousNavigatorParams& cnav) {
  Scenario sc;
  sc.world = load_world_map(o.world);
  sc.sim = sim;
  sc.nav = nav;
  if (o.cell_size_m) {
    DeriveParams dp;
    dp.cell_size_m = *o.cell_size_m;
    dp.occupied_fraction = o.occupied_fraction;
    dp.world_name = o.world.filename().string();
    DerivedMap dm = derive_coarse_map(sc.world, dp);
    sc.coarse = std::move(dm.map);
    sc.reg.affine = dm.affine;
    sc.reg.world = o.world;
  } else {
    sc.reg = read_registration(o.registration);
    if (!same_file(sc.reg.world, o.world)) {
      throw UsageError(o.registration.string() + ": registers the coarse map on " + sc.reg.world.string() +
                       ", not on --world " + o.world.string());
    }
    const fs::path coarse = o.coarse.empty() ? sc.reg.coarse : o.coarse;
    if (!o.coarse.empty() && !same_file(sc.reg.coarse, o.coarse)) {
      throw UsageError(o.registration.string() + ": is the registration of " + sc.reg.coarse.string() +
                       ", not of --coarse " + o.coarse.string());
    }
    sc.coarse = load_coarse_map(coarse);
  }
  sc.coarse = sc.coarse.with_unknown_as(UnknownPolicy::kAsOccupied);
  if (o.scale_hint) {
    const auto hint = sc.coarse.metadata().nominal_cell_size_m;
    if (!hint) throw UsageError("--scale-hint: the coarse map has no nominal cell size (set one with cmn-map --cell-size-m)");
    sc.nav = scaled_to_cell(sc.nav, *hint);
  }
  if (!o.scale_range.empty()) {
    if (o.scale_hint) throw UsageError("--scale-range: give it or --scale-hint, not both");
    if (!(o.scale_range[0] <= o.scale_range[1]))
      throw UsageError("--scale-range: MIN must not exceed MAX");
    sc.nav = with_unknown_scale(sc.nav, o.scale_range[0], o.scale_range[1], o.scale_prior_m, o.per_axis_scale);
    sc.scale_estimated = o.scale_range[0] < o.scale_range[1];
  }
  const double det = std::abs(sc.reg.affine.block<2, 2>(0, 0).determinant());
  sc.cell_size_m = 1.0 / std::sqrt(det);
  const Eigen::Matrix2d per_cell = sc.reg.affine.block<2, 2>(0, 0).inverse();  // world metres per (col, row)
  sc.scale_truth_m_per_cell = {per_cell.col(0).norm(), per_cell.col(1).norm()};
  sc.budget = o.budget;
  sc.kidnap_at_step = o.kidnap_at_step;
  sc.motion = o.motion;
  sc.perception = o.perception;
  sc.camera = trial_camera(o.camera_height_m);
  sc.depth = trial_depth_occupancy(sc.camera);
  sc.lockstep.control_rate_hz = o.control_rate_hz;
  sc.odom_yaw_drift_sigma_rad = o.odom_drift_deg * std::numbers::pi / 180.0;
  sc.odom_distance_sigma_fraction = o.odom_distance_noise;
  if (o.goal.size() == 2) {
    const CellIndex g{o.goal[0], o.goal[1]};
    if (!sc.coarse.in_bounds(g)) throw UsageError("--goal: (" + std::to_string(g.row) + ", " + std::to_string(g.col) +
                                                  ") is outside the " + std::to_string(sc.coarse.rows()) + "x" +
                                                  std::to_string(sc.coarse.cols()) + " coarse map");
    if (!sc.coarse.is_free(g)) throw UsageError("--goal: (" + std::to_string(g.row) + ", " + std::to_string(g.col) +
                                                ") is an occupied cell of the coarse map");
    sc.fixed_goal = g;
  }
  if (!prepare_scenario(sc)) {
    throw UsageError(o.world.string() + ": no two connected free cells of the coarse map have room for a robot of "
                     "radius " + std::to_string(sim.robot_radius_m) + " m: no trial can be drawn");
  }
  if (sc.fixed_goal && !sc.cell_has_room[sc.coarse.index(*sc.fixed_goal)]) {
    throw UsageError("--goal: no point of that cell has room for the robot in the world");
  }
  // The obstacle stop guards the simulated robot's own footprint, as cmnd's does (robot.radius_m).
  if (sc.sim.robot_radius_m > 1.0)
    throw UsageError("--robot-radius-m: " + std::to_string(sc.sim.robot_radius_m) +
                     " m is more than the obstacle stop's 1 m footprint limit");
  sc.lockstep.control.obstacle.robot_radius_m = sc.sim.robot_radius_m;
  sc.lockstep.control.obstacle.decel_mps2 = sc.lockstep.control.controllers.linear_accel_mps2;
  sc.lockstep.validate();
  set_continuous(sc, o, cnav);
  if (o.kidnap_at_step > 0 && o.budget > 0 && o.kidnap_at_step > o.budget)
    throw UsageError("--kidnap-at-step " + std::to_string(o.kidnap_at_step) + " is past the --budget of " +
                     std::to_string(o.budget) + " steps: the robot would never be carried");
  return sc;
}

void progress(int done, int total, double elapsed_s) {
  const int width = 40;
  const int filled = total ? width * done / total : width;
  std::fprintf(stderr, "\r[%.*s%*s] %d/%d trials  %.1f s", filled, "========================================",
               width - filled, "", done, total, elapsed_s);
  std::fflush(stderr);
}

std::vector<TrialResult> run_all(const Scenario& sc, const Options& o) {
  std::vector<TrialResult> results(static_cast<std::size_t>(o.trials));
  std::atomic<int> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::string failure;
  std::mutex failure_mutex;
  const auto worker = [&] {
    for (int i; (i = next.fetch_add(1)) < o.trials && !failed;) {
      try {
        results[static_cast<std::size_t>(i)] = run_trial(sc, o.seed + static_cast<std::uint64_t>(i));
      } catch (const std::exception& e) {
        std::lock_guard lock(failure_mutex);
        failure = "trial " + std::to_string(i) + ": " + e.what();
        failed = true;
      }
      ++done;
    }
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int j = 0; j < std::min(o.jobs, o.trials); ++j) pool.emplace_back(worker);
  while (done < o.trials && !failed) {
    if (!o.quiet)
      progress(done, o.trials, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (auto& t : pool) t.join();
  if (!o.quiet) {
    progress(done, o.trials, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::fputc('\n', stderr);
  }
  if (failed) throw std::runtime_error(failure);
  return results;
}

nlohmann::json config_json(const Options& o, const Scenario& sc) {
  nlohmann::json j;
  j["world"] = o.world.string();
  j["coarse_rows"] = sc.coarse.rows();
  j["coarse_cols"] = sc.coarse.cols();
  j["cell_size_m"] = sc.cell_size_m;
  j["trials"] = o.trials;
  j["seed"] = o.seed;
  j["motion"] = motion_mode_name(sc.motion);
  j["navigator"] = navigator_kind_name(sc.navigator);
  j["perception"] = cmn::perception_name(sc.perception);
  if (sc.perception != cmn::Perception::kLidar) {
    j["camera"] = {{"width_px", sc.camera.width_px / sc.camera.decimation},
                   {"height_px", sc.camera.height_px / sc.camera.decimation},
                   {"decimation", sc.camera.decimation},
                   {"mount_height_m", sc.camera.mount.z_m},
                   {"band_m", {sc.depth.min_height_m, sc.depth.max_height_m}},
                   {"depth_m", {sc.depth.min_depth_m, sc.depth.max_depth_m}},
                   {"corner_fill", sc.nav.depth_corner_fill && sc.perception == cmn::Perception::kDepth}};
  }
  if (sc.navigator == NavigatorKind::kContinuous) {
    j["continuous_period_s"] = sc.continuous_period_s;
    j["goals"] = sc.goals;
    j["tracker"] = tracker_kind_name(sc.cnav.tracker.kind);
    j["measurement"] = sc.cnav.filter.measurement == ParticleMeasurement::kLikelihoodField ? "field" : "patch";
    j["initial_particles"] = sc.cnav.filter.initial_particles;
    j["min_particles"] = sc.cnav.filter.min_particles;
    j["rival_window_scans"] = sc.cnav.filter.rival_window_scans;
    j["max_particles"] = sc.cnav.filter.max_particles;
    j["particle_scale_range_m_per_cell"] = {sc.cnav.filter.scale_min_m_per_cell, sc.cnav.filter.scale_max_m_per_cell};
  }
  j["control_rate_hz"] = sc.motion == MotionMode::kPhysics ? nlohmann::json(sc.lockstep.control_rate_hz)
                                                           : nlohmann::json();
  j["kidnap_at_step"] = o.kidnap_at_step;
  j["blocked_memory_steps"] = sc.nav.blocked_memory_steps;
  j["collapse_mix"] = sc.nav.collapse_mix;
  j["collapse_log_ratio"] = sc.nav.collapse_log_ratio;
  j["fit_drop_nats"] = sc.nav.fit_drop_nats;
  j["fit_drop_sigmas"] = sc.nav.fit_drop_sigmas;
  j["budget"] = o.budget == 0 ? nlohmann::json("max(500, 4*shortest+200)") : nlohmann::json(o.budget);
  j["robot_radius_m"] = sc.sim.robot_radius_m;
  j["lidar_beams"] = sc.sim.lidar.beams;
  j["lidar_noise_m"] = sc.sim.lidar.range_noise_sigma_m;
  j["lidar_dropout"] = sc.sim.lidar.dropout_probability;
  j["forward_noise"] = sc.sim.noise.forward_fraction_sigma;
  j["pivot_noise_deg"] = o.pivot_noise_deg;
  if (sc.motion == MotionMode::kDiscrete) {
    j["odom_drift_deg"] = o.odom_drift_deg;
    j["odom_distance_noise"] = o.odom_distance_noise;
  } else {
    j["odom_distance_scale_sigma"] = sc.lockstep.odometry.distance_scale_sigma;
    j["odom_yaw_drift_rad_per_rad"] = sc.lockstep.odometry.yaw_drift_sigma_rad_per_rad;
    j["odom_yaw_drift_rad_per_m"] = sc.lockstep.odometry.yaw_drift_sigma_rad_per_m;
    j["linear_slip_sigma"] = sc.sim.physics.linear_slip_sigma;
    j["angular_slip_sigma"] = sc.sim.physics.angular_slip_sigma;
    j["wheel_lag_s"] = sc.sim.physics.wheel_lag_s;
  }
  j["subcells"] = sc.nav.filter.subcells;
  j["invisible_fraction"] = sc.sim.invisible_fraction;
  j["gamma"] = sc.nav.filter.gamma;
  j["likelihood_floor"] = sc.nav.filter.likelihood_floor;
  j["occupied_saturation"] = sc.nav.filter.occupied_saturation;
  j["prune_below"] = sc.nav.filter.prune_below_max;
  j["odometry_sigma"] = sc.nav.odometry_sigma_fraction;
  j["binarize"] = sc.nav.filter.binarize;
  j["explore_below_p"] = sc.nav.policy.explore_below_p;
  j["arrive_above_p"] = sc.nav.policy.arrive_above_p;
  j["confidence_radius_cells"] = sc.nav.policy.confidence_radius_cells;
  j["belief_planning"] = sc.nav.policy.belief_planning;
  j["heading_trim_max_deg"] = o.heading_trim_max_deg;
  j["align_at_start"] = sc.nav.policy.align_at_start;
  j["seek_information"] = sc.nav.seek_information;
  j["explore_horizon"] = sc.nav.explorer.horizon_steps;
  j["explore_hypotheses"] = sc.nav.explorer.hypotheses;
  j["arrival_needs_estimate_on_goal"] = sc.nav.policy.arrival_needs_estimate_on_goal;
  j["step_m"] = sc.nav.step_m;
  j["assumed_cell_m"] = sc.nav.assumed_cell_m;
  j["measure_after_m"] = sc.nav.measure_after_m;
  j["grid_side_m"] = sc.nav.grid.m_per_px * sc.nav.grid.size_px;
  j["patch_cells"] = sc.nav.filter.patch_cells;
  j["scale_hint"] = o.scale_hint;
  if (sc.scale_estimated) {
    j["scale_range_m_per_cell"] = o.scale_range;
    j["scale_prior_m_per_cell"] = o.scale_prior_m > 0.0 ? nlohmann::json(o.scale_prior_m) : nlohmann::json();
    j["per_axis_scale"] = o.per_axis_scale;
    j["scale_ratio"] = sc.nav.scale.ratio;
    j["scale_evidence_exponent"] = sc.nav.scale.evidence_exponent;
    j["scale_drift_per_m"] = sc.nav.scale.drift_per_m;
    j["scale_wall_penalty"] = sc.nav.scale.wall_crossing_penalty;
    j["scale_prune"] = sc.nav.scale.prune_below;
    j["scale_search_without_subcells"] = sc.nav.scale.search_without_subcells;
    j["scale_search_until_log_spread"] = sc.nav.scale.search_until_log_spread;
  }
  return j;
}

// cmn-sim merge OUT.json PART.json... [--markdown NAME]: the trials of several runs (shards, or one
// run per sketch) as one result, the summary computed again over all of them.
int run_merge(int argc, char** argv) {
  CLI::App app{"cmn-sim merge: the trials of several cmn-sim --json results as one", "cmn-sim merge"};
  fs::path out;
  std::vector<fs::path> parts;
  std::string markdown;
  app.add_option("OUT", out, "the merged result (.json)")->required();
  app.add_option("PARTS", parts, "cmn-sim --json results")->required()->check(CLI::ExistingFile);
  app.add_option("--markdown", markdown, "also print the summary as a markdown table row labelled NAME");
  try {
    app.parse(argc - 1, argv + 1);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cmn-sim merge: " << e.what() << " (see cmn-sim merge --help)\n";
    return 2;
  }
  nlohmann::json merged;
  merged["trials"] = nlohmann::json::array();
  std::vector<TrialResult> results;
  int rows = 0, cols = 0;
  for (const fs::path& p : parts) {
    std::ifstream in(p);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("trials") || !j["trials"].is_array())
      throw UsageError(p.string() + ": not a cmn-sim --json result (no \"trials\" list)");
    if (merged.find("config") == merged.end()) {
      merged["config"] = j.value("config", nlohmann::json::object());
      rows = merged["config"].value("coarse_rows", 0);
      cols = merged["config"].value("coarse_cols", 0);
    }
    merged["config"]["merged_from"].push_back(p.string());
    for (const nlohmann::json& t : j["trials"]) {
      try {
        results.push_back(trial_from_json(t));
      } catch (const std::invalid_argument& e) {
        throw UsageError(p.string() + ": " + e.what());
      }
      merged["trials"].push_back(t);
    }
  }
  if (results.empty()) throw UsageError("merge: the parts hold no trial");
  const Summary s = summarize(results);
  merged["summary"] = summary_json(s);
  const std::string text = merged.dump(1) + "\n";
  write_file_atomically(out, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  std::cout << "merged " << results.size() << " trials: " << summary_line(s) << "\n";
  if (!markdown.empty()) std::cout << markdown_row(markdown, rows, cols, s) << "\n";
  return 0;
}

int run(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "merge") return run_merge(argc, argv);
  CLI::App app{"cmn-sim: batch simulation of discrete CMN on a world map and a coarse map of it", "cmn-sim"};
  Options o;
  SimParams sim;
  NavigatorParams nav;
  ContinuousNavigatorParams cnav;
  std::string navigator = "discrete", tracker = "rpp", measurement = "field";
  std::size_t particles = 0;
  app.add_option("--world", o.world, "ground-truth world, ROS map_server YAML")->required();
  auto* coarse = app.add_option("--coarse", o.coarse, "coarse map (.cmap/.png/...); default: the registration's");
  auto* reg = app.add_option("--registration", o.registration, "where the coarse map lies on the world (.reg.yaml)");
  auto* cell = app.add_option_function<double>("--cell-size-m", [&o](double s) { o.cell_size_m = s; },
                                               "derive the coarse map from the world at this cell size instead")
                   ->check(CLI::PositiveNumber);
  cell->excludes(coarse)->excludes(reg);
  app.add_option("--occupied-fraction", o.occupied_fraction,
                 "with --cell-size-m: a cell is occupied from this fraction of occupied area")
      ->check(CLI::Range(0.001, 1.0))->capture_default_str();
  coarse->needs(reg);
  app.add_option("--trials", o.trials, "number of trials")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--seed", o.seed, "trial i uses seed SEED + i")->capture_default_str();
  app.add_option("--jobs", o.jobs, "worker threads (results do not depend on it)")
      ->check(CLI::Range(1, 256))->capture_default_str();
  app.add_option("--collapse-mix", nav.collapse_mix,
                 "mix this much uniform into the belief when a scan fits it worse than a random place (0: never)")
      ->check(CLI::Range(0.0, 0.99))->capture_default_str();
  app.add_option("--collapse-log-ratio", nav.collapse_log_ratio,
                 "log of evidence over uniform evidence below which the truth counts as lost")
      ->check(CLI::Range(-50.0, -0.001))->capture_default_str();
  app.add_option("--fit-drop-nats", nav.fit_drop_nats,
                 "also mix when a scan's log evidence falls this far below its running average (0: never)")
      ->check(CLI::Range(0.0, 50.0))->capture_default_str();
  app.add_option("--fit-drop-sigmas", nav.fit_drop_sigmas,
                 "the fall must also exceed this many standard deviations of the fit about that average (0: no such test)")
      ->check(CLI::Range(0.0, 20.0))->capture_default_str();
  app.add_option("--blocked-memory-steps", nav.blocked_memory_steps,
                 "iterations a cell the robot could not enter stays blocked for the planner")
      ->check(CLI::Range(0, 100000))->capture_default_str();
  app.add_option("--kidnap-at-step", o.kidnap_at_step,
                 "carry the robot elsewhere in its region before this step, without telling it (0: never)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--budget", o.budget, "step budget per trial; 0: max(500, 4 x shortest path + 200)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--goal", o.goal, "fixed goal cell ROW COL (default: random per trial)")->expected(2);
  app.add_option("--json", o.json, "write all results as JSON (docs/DESIGN.md 6.3)");
  app.add_option("--render", o.render, "draw the first trial (frames over time) into this PNG");
  app.add_option("--render-perception", o.render_perception,
                 "draw the LiDAR, depth-panorama and fused local grids at the first trial's start into this PNG "
                 "(LiDAR-hidden obstacles are table tops to the camera: see --invisible-fraction)");
  app.add_option("--trace", o.trace, "write the first trial step by step into this CSV");
  app.add_flag("--quiet", o.quiet, "no progress bar");
  app.add_option("--navigator", navigator,
                 "discrete: stop, measure, one action (seed 3.2); continuous: particle filter and path tracking, "
                 "a twist every --continuous-period-s (seed 3.3; physics motion only)")
      ->check(CLI::IsMember({"discrete", "continuous"}))
      ->capture_default_str();
  std::string perception = "lidar";
  app.add_option("--perception", perception,
                 "discrete: what the filter measures with. lidar: the scan; depth: a 4-pivot panorama of a simulated "
                 "D435 (212 x 120, decimated) whenever the robot measures, with the corner fill; fused: both "
                 "(LiDAR-hidden obstacles are table tops to the camera: see --invisible-fraction)")
      ->check(CLI::IsMember({"lidar", "depth", "fused"}))
      ->capture_default_str();
  app.add_option("--camera-height-m", o.camera_height_m,
                 "depth and fused: the simulated camera's height over the floor (level); a table top is in its view "
                 "from (top height - this) / tan 29 deg away")
      ->check(CLI::Range(0.1, 2.0))
      ->capture_default_str();
  app.add_option("--filter-threads", o.filter_threads,
                 "continuous: threads per trial weighing the particles (results do not depend on it; --jobs already "
                 "runs trials in parallel)")
      ->check(CLI::Range(1, 64))->capture_default_str();
  app.add_option("--continuous-period-s", o.continuous_period_s, "continuous: sim seconds per iteration (one twist)")
      ->check(CLI::Range(0.02, 2.0))
      ->capture_default_str();
  app.add_option("--goals", o.goals,
                 "continuous: goals in a row in one trial, each drawn after the last arrival (its own step budget)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--tracker", tracker, "continuous: path tracking, thesis (seed 3.3.2) or rpp (regulated pure pursuit)")
      ->check(CLI::IsMember({"thesis", "rpp"}))
      ->capture_default_str();
  app.add_option("--measurement", measurement,
                 "continuous: the particles' measurement, field (likelihood field) or patch (the thesis's MSE)")
      ->check(CLI::IsMember({"field", "patch"}))
      ->capture_default_str();
  app.add_option("--particles", particles, "continuous: initial and largest particle count (default 100000)")
      ->check(CLI::Range(1, 10000000));
  app.add_option("--min-particles", cnav.filter.min_particles, "continuous: fewest particles KLD sampling keeps")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  app.add_option("--rival-window", cnav.filter.rival_window_scans,
                 "continuous: recent scans scored over the whole map before an arrival; a place that fits them "
                 "as well stops it (0: no check)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  std::string motion = "physics";
  app.add_option("--motion", motion,
                 "physics: the real controllers drive a unicycle with slip at the control rate; "
                 "discrete: WorldSim's noisy forward and pivot actions (faster, the older model)")
      ->check(CLI::IsMember({"physics", "discrete"}))->capture_default_str();
  app.add_option("--control-rate-hz", o.control_rate_hz, "physics mode: control (and physics) rate, sim time")
      ->check(CLI::Range(10.0, 10000.0))->capture_default_str();
  app.add_flag("--scale-hint", o.scale_hint,
               "the robot uses the coarse map's nominal cell size: local grid = 3 cells, one step = one cell");
  auto* range = app.add_option("--scale-range", o.scale_range,
                                "MIN MAX: the map's scale is unknown; the robot estimates its metres per cell in this "
                                "range (a bank of filters, estimators/scale_bank.hpp)")
                    ->expected(2)->check(CLI::PositiveNumber);
  app.add_option("--scale-prior", o.scale_prior_m, "with --scale-range: a rough hint of the cell size, m (may be off by 2x)")
      ->check(CLI::PositiveNumber)->needs(range);
  app.add_flag("--per-axis-scale", o.per_axis_scale, "with --scale-range: estimate the scale along columns and rows apart")
      ->needs(range);
  app.add_option("--scale-ratio", nav.scale.ratio, "with --scale-range: ratio between neighbouring scale layers")
      ->check(CLI::Range(1.01, 2.0))->capture_default_str()->needs(range);
  app.add_option("--scale-evidence-exponent", nav.scale.evidence_exponent,
                 "with --scale-range: scale weights grow with the evidence to this power")
      ->check(CLI::Range(0.01, 1.0))->capture_default_str()->needs(range);
  app.add_option("--scale-drift-per-m", nav.scale.drift_per_m,
                 "with --scale-range: share of mass moving to each neighbouring scale per metre driven")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str()->needs(range);
  app.add_option("--scale-prune", nav.scale.prune_below,
                 "with --scale-range: scale layers whose weight falls below this stop being updated")
      ->check(CLI::Range(0.0, 0.099))->capture_default_str()->needs(range);
  app.add_flag_callback("--no-scale-search", [&nav] { nav.scale.search_without_subcells = false; },
                        "with --scale-range: sub-cell states from the start, not only once the scale has settled")
      ->needs(range);
  app.add_option("--scale-search-until", nav.scale.search_until_log_spread,
                 "with --scale-range: the search (one state per cell) ends when the spread of log scale falls to this")
      ->check(CLI::Range(0.001, 2.0))->capture_default_str()->needs(range);
  app.add_option("--scale-wall-penalty", nav.scale.wall_crossing_penalty,
                 "with --scale-range: weight kept per cell a layer's map says the robot drove through a wall (1: off)")
      ->check(CLI::Range(0.001, 1.0))->capture_default_str()->needs(range);
  app.add_option("--markdown", o.markdown, "also print the summary as a markdown table row labelled NAME");
  // World and sensor noise.
  app.add_option("--robot-radius-m", sim.robot_radius_m, "robot disc radius")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--beams", sim.lidar.beams, "LiDAR beams over 360 degrees")->check(CLI::Range(8, 100000))->capture_default_str();
  app.add_option("--lidar-noise-m", sim.lidar.range_noise_sigma_m, "LiDAR range noise sigma")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--dropout", sim.lidar.dropout_probability, "LiDAR beam dropout probability")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--invisible-fraction", sim.invisible_fraction, "share of small obstacles the LiDAR misses")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--forward-noise", sim.noise.forward_fraction_sigma,
                 "forward distance error sigma, fraction (physics mode: the slow wheel slip's sigma)")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--pivot-noise-deg", o.pivot_noise_deg, "quarter-turn pivot error sigma, degrees (physics mode: the turn slip's, per quarter turn)")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--odom-drift-deg", o.odom_drift_deg, "discrete mode: odometry yaw drift per pivot, degrees sigma")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--odom-distance-noise", o.odom_distance_noise, "discrete mode: odometry distance error sigma, fraction")->check(CLI::Range(0.0, 0.5))->capture_default_str();
  // Filter and policy.
  app.add_option("--gamma", nav.filter.gamma, "likelihood exponent")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--likelihood-floor", nav.filter.likelihood_floor, "likelihood floor")->check(CLI::Range(1e-300, 0.999))->capture_default_str();
  app.add_option("--occupied-saturation", nav.filter.occupied_saturation,
                 "an occupied cell is fully matched once this fraction of its block is occupied (1: plain MSE)")
      ->check(CLI::Range(0.001, 1.0))->capture_default_str();
  app.add_option("--prune-below", nav.filter.prune_below_max,
                 "after each measurement, drop states below this fraction of the best state's mass (0: keep all)")
      ->check(CLI::Range(0.0, 1e-3))->capture_default_str();
  app.add_flag_callback("--soft", [&nav] { nav.filter.binarize = false; }, "compare the soft local occupancy, not binarized");
  app.add_option("--explore-below-p", nav.policy.explore_below_p, "explore while the estimate's mass is below this")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--arrive-above-p", nav.policy.arrive_above_p, "declare arrival at the goal above this mass")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--estimate-switch-ratio", nav.policy.estimate_switch_ratio,
                 "the estimate moves to a new state only when it is this many times more probable")
      ->check(CLI::Range(1.0, 100.0))->capture_default_str();
  app.add_option("--confidence-radius", nav.policy.confidence_radius_cells,
                 "the estimate's confidence sums its heading's mass within this many cells")
      ->check(CLI::Range(0, 3))->capture_default_str();
  app.add_flag_callback("--arrive-on-area", [&nav] { nav.policy.arrival_needs_estimate_on_goal = false; },
                        "declare arrival on the goal area's mass alone, the estimate may be a neighbour");
  app.add_flag_callback("--no-blocked-goal-arrival", [&nav] { nav.policy.arrive_when_goal_blocked = false; },
                        "arrive only with the estimate on the goal, not from next to it when the way in is blocked");
  app.add_flag_callback("--no-seek-evidence", [&nav] { nav.policy.seek_evidence_at_goal = false; },
                        "on the goal but unsure: do not drive on to a wall for a better scan");
  app.add_flag_callback("--mode-planning", [&nav] { nav.policy.belief_planning = false; },
                        "plan for the most probable state alone (A*), not over the whole belief");
  app.add_option("--heading-trim-max-deg", o.heading_trim_max_deg,
                 "line the heading up with the walls when they are within this many degrees (0: never)")
      ->check(CLI::Range(0.0, 44.0))->capture_default_str();
  app.add_flag_callback("--seek-information", [&nav] { nav.seek_information = true; },
                        "explore where the most probable states would see different things, not on until a wall");
  app.add_option("--explore-horizon", nav.explorer.horizon_steps, "steps the information-seeking exploration looks ahead")
      ->check(CLI::Range(1, 16))->capture_default_str();
  app.add_option("--explore-hypotheses", nav.explorer.hypotheses, "most probable states the exploration tells apart")
      ->check(CLI::Range(2, 1024))->capture_default_str();
  app.add_flag_callback("--no-align-at-start", [&nav] { nav.policy.align_at_start = false; },
                        "the first wall trim is bounded by --heading-trim-max-deg too (before: any angle up to 44)");
  app.add_option("--arrival-confirmations", nav.policy.arrival_confirmations,
                 "measurements from different spots that must agree before arrival")
      ->check(CLI::Range(1, 10))->capture_default_str();
  app.add_option("--measure-after-m", nav.measure_after_m, "measure only after translating this far")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--step-m", nav.step_m, "distance of one forward action")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--assumed-cell-m", nav.assumed_cell_m, "cell size the filter assumes for p_move")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--patch-cells", nav.filter.patch_cells, "neighbourhood compared with the local grid: 3, 5 or 7 cells")
      ->check(CLI::IsMember({3, 5, 7}))->capture_default_str();
  app.add_option("--subcells", nav.filter.subcells, "sub-cell states per cell and axis (1: one per cell)")
      ->check(CLI::Range(1, 4))->capture_default_str();
  app.add_option("--odometry-sigma", nav.odometry_sigma_fraction, "distance error the filter assumes, fraction")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  auto* grid_res = app.add_option("--grid-m-per-px", nav.grid.m_per_px,
                                  "local occupancy resolution (grid side = 128 px x this; default: the patch of assumed cells)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--ray-width", nav.rays.ray_width_px, "LiDAR rays drawn this many px wide")->check(CLI::Range(1, 15))->capture_default_str();
  app.add_option("--uniform-mix", nav.uniform_mix, "belief mixed with uniform per iteration")->check(CLI::Range(0.0, 0.5))->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cmn-sim: " << e.what() << " (see cmn-sim --help)\n";
    return 2;
  }
  if (!o.cell_size_m && o.registration.empty())
    throw UsageError("give --registration (with or without --coarse), or --cell-size-m");
  o.motion = motion == "discrete" ? MotionMode::kDiscrete : MotionMode::kPhysics;
  o.navigator = navigator == "continuous" ? NavigatorKind::kContinuous : NavigatorKind::kDiscrete;
  o.perception = perception == "depth"   ? cmn::Perception::kDepth
                 : perception == "fused" ? cmn::Perception::kFused
                                         : cmn::Perception::kLidar;
  if (o.perception != cmn::Perception::kLidar && o.navigator == NavigatorKind::kContinuous)
    throw UsageError("--perception " + perception + ": the depth panorama is the discrete navigator's (seed 3.2.2)");
  cnav.tracker.kind = tracker == "thesis" ? TrackerKind::kThesis : TrackerKind::kRegulatedPurePursuit;
  cnav.filter.measurement = measurement == "patch" ? ParticleMeasurement::kPatchMse : ParticleMeasurement::kLikelihoodField;
  if (particles > 0) cnav.filter.initial_particles = cnav.filter.max_particles = particles;
  if (cnav.filter.min_particles > cnav.filter.max_particles)
    throw UsageError("--min-particles " + std::to_string(cnav.filter.min_particles) + " exceeds the particle count " +
                     std::to_string(cnav.filter.max_particles));
  sim.noise.pivot_sigma_rad = o.pivot_noise_deg * std::numbers::pi / 180.0;
  // The continuous model's slow slip is the error of one action-sized motion (PhysicsParams).
  sim.physics.linear_slip_sigma = sim.noise.forward_fraction_sigma;
  sim.physics.angular_slip_sigma = sim.noise.pivot_sigma_rad / (std::numbers::pi / 2);
  nav.robot_radius_m = sim.robot_radius_m;  // the robot knows its own footprint
  if (grid_res->count() == 0) nav.grid.m_per_px = nav.filter.patch_cells * nav.assumed_cell_m / nav.grid.size_px;
  nav.policy.heading_trim_max_rad = o.heading_trim_max_deg * std::numbers::pi / 180.0;

  const Scenario sc = load_scenario(o, sim, nav, cnav);
  std::cerr << "cmn-sim: " << o.world.filename().string() << ": coarse map " << sc.coarse.rows() << "x"
            << sc.coarse.cols() << " cells of " << sc.cell_size_m << " m, " << o.trials << " trials, "
            << o.jobs << " jobs, " << motion_mode_name(sc.motion) << " motion, " << navigator_kind_name(sc.navigator)
            << " navigator\n";
  const std::vector<TrialResult> results = run_all(sc, o);
  const Summary s = summarize(results);
  std::cout << o.world.filename().string() << ": " << summary_line(s) << "\n";
  if (!o.markdown.empty()) std::cout << markdown_row(o.markdown, sc.coarse.rows(), sc.coarse.cols(), s) << "\n";

  if (!o.json.empty()) {
    nlohmann::json j;
    j["config"] = config_json(o, sc);
    j["trials"] = nlohmann::json::array();
    for (const auto& r : results) j["trials"].push_back(trial_json(r));
    j["summary"] = summary_json(s);
    const std::string text = j.dump(1) + "\n";
    write_file_atomically(o.json, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }
  if (!o.render_perception.empty()) {
    write_perception_render(o.render_perception, sc, o.seed);
    std::cerr << "cmn-sim: wrote " << o.render_perception.string() << " (trial seed " << o.seed << "'s start)\n";
  }
  if (!o.render.empty() || !o.trace.empty()) {
    std::vector<TrialFrame> frames;
    const TrialResult r = run_trial(sc, o.seed, &frames);
    for (const fs::path& out : {o.render, o.trace}) {
      if (out.empty()) continue;
      if (out == o.render) write_render(out, sc, r, frames);
      else write_trace(out, sc, frames);
      std::cerr << "cmn-sim: wrote " << out.string() << " (trial seed " << o.seed << ", " << frames.size()
                << " steps)\n";
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  cv::setNumThreads(1);  // trials run in parallel already; OpenCV's own pool would compete
  return cmn::tools::guarded_main("cmn-sim", [&] { return run(argc, argv); });
}
