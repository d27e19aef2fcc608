#include "estimators/particle_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/signed_distance_field.hpp"
#include "tests/support/coarse_raycast.hpp"
#include "tests/support/map_text.hpp"
#include "tests/support/test_room.hpp"
#include "tests/support/validate_message.hpp"

// tests/support/counting_new.hpp is included once per binary (by another test).
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn {
namespace {

using cmn::testing::from_rows;
using cmn::testing::raycast_scan;
constexpr double kPi = std::numbers::pi;

// An L-shaped room with a pillar and a nook: no two places look alike.
CoarseMap room() { return cmn::testing::l_room(); }

// The truth: a robot in the room that drives forward and turns left at walls.
struct Truth {
  double x, y, yaw;  // cells, rad
};

// One step of the scripted drive: 0.15 m forward when the cell 0.8 ahead is free, otherwise a
// left turn of 60 degrees. Returns the odometry delta the wheels report (exact).
Pose2 drive(const CoarseMap& map, Truth& t, double m_per_cell) {
  const double ahead = 0.8;
  const double ax = t.x + ahead * std::cos(t.yaw), ay = t.y - ahead * std::sin(t.yaw);
  if (map.is_free({static_cast<int>(std::floor(ay)), static_cast<int>(std::floor(ax))})) {
    const double d = 0.15;
    t.x += d / m_per_cell * std::cos(t.yaw);
    t.y -= d / m_per_cell * std::sin(t.yaw);
    return Pose2(d, 0.0, 0.0);
  }
  t.yaw = wrap_angle_rad(t.yaw + kPi / 3.0);
  return Pose2(0.0, 0.0, kPi / 3.0);
}

double yaw_error(double a, double b) { return std::abs(wrap_angle_rad(a - b)); }

// Runs `steps` of drive + update; returns the last estimate.
ParticleEstimate run(ParticleFilter& pf, const CoarseMap& map, Truth& t, double m_per_cell, int steps,
                     std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (int k = 0; k < steps; ++k) {
    const Pose2 d = drive(map, t, m_per_cell);
    // The odometry the filter sees: 3% and 2 degrees of noise on what the wheels did.
    pf.predict(Pose2(d.x() * (1.0 + 0.03 * g(rng)), d.y(), d.yaw_rad + 0.035 * g(rng)));
    pf.measure(raycast_scan(map, t.x, t.y, t.yaw, m_per_cell, 180, 12.0, 0.02, &rng));
    pf.resample();
  }
  return pf.estimate();
}

TEST(SignedDistanceField, IsHalfACellAtCellCentresBesideAWallAndNegativeInside) {
  const CoarseMap map = from_rows({"#...", "#...", "####"});
  const SignedDistanceField f(map, 4);
  // Sample centres sit at (i + 0.5) / 4: the value there is exact.
  EXPECT_NEAR(f.at(1.375, 0.625), 0.375, 1e-6);   // free, the west wall 0.375 away
  EXPECT_NEAR(f.at(2.625, 1.875), 0.125, 1e-6);   // free, the wall below 0.125 away
  EXPECT_NEAR(f.at(0.875, 1.375), -0.125, 1e-6);  // inside the west wall, 0.125 from free
  EXPECT_NEAR(f.at(0.375, 1.375), -0.625, 1e-6);
  EXPECT_NEAR(f.at(0.875, 2.125), -std::hypot(0.125, 0.125), 0.13);  // diagonal to the free corner
  // Elsewhere a lookup is the nearest sample: within half a sample of the true distance.
  EXPECT_NEAR(f.at(1.5, 0.5), 0.5, 0.125 + 1e-6);
  EXPECT_EQ(f.at(-0.1, 1.0), SignedDistanceField::kOutsideCells);
  EXPECT_EQ(f.at(1.0, 3.0), SignedDistanceField::kOutsideCells);
  EXPECT_EQ(f.at(std::nan(""), 1.0), SignedDistanceField::kOutsideCells);
  EXPECT_EQ(f.at(1e300, 1.0), SignedDistanceField::kOutsideCells);
}

TEST(SignedDistanceField, RefusesAnEmptyMapAndABadSampleCount) {
  EXPECT_THROW(SignedDistanceField(CoarseMap(), 4), std::invalid_argument);
  EXPECT_THROW(SignedDistanceField(room(), 0), std::invalid_argument);
  EXPECT_THROW(SignedDistanceField(room(), 17), std::invalid_argument);
}

TEST(ParticleFilterParams, NamesTheFieldThatIsOutOfRange) {
  const auto message = [](auto change) { return cmn::testing::validate_message<ParticleFilterParams>(change); };
  EXPECT_NE(message([](auto& p) { p.min_particles = 0; }).find("min_particles"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.max_particles = 10; }).find("max_particles"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.initial_particles = 1; }).find("initial_particles"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.scale_min_m_per_cell = 0.0; }).find("scale_min"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.scale_max_m_per_cell = -1.0; }).find("scale_max"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.scale_max_m_per_cell = 0.1; }).find("scale_max"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.alpha3 = std::nan(""); }).find("alpha3"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.max_beams = 0; }).find("max_beams"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.z_rand = 1.0; }).find("z_rand"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.patch_cells = 4; }).find("patch_cells"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.alpha_fast = 0.0001; }).find("alpha_slow"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.wall_depth_cells = -0.5; }).find("wall_depth_cells"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.beam_skip_threshold = 2.0; }).find("beam_skip_threshold"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.beam_skip_max_fraction = -0.1; }).find("beam_skip_max_fraction"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.beam_skip_sample = 0; }).find("beam_skip_sample"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.beam_skip_cells = std::nan(""); }).find("beam_skip_cells"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.seed_per_cell_side = 9; }).find("seed_per_cell_side"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.seed_yaw_steps = 2; }).find("seed_yaw_steps"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.seed_log_scale_step = 0.0; }).find("seed_log_scale_step"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.seed_temper = 1.5; }).find("seed_temper"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.seed_max_poses = 10; }).find("seed_max_poses"), std::string::npos);
  EXPECT_EQ(message([](auto&) {}), "accepted");
}

TEST(ParticleFilter, RefusesAMapWithNoFreeCell) {
  try {
    ParticleFilter pf(from_rows({"###", "###"}), ParticleFilterParams{}, 1);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no free cell"), std::string::npos);
  }
}

TEST(ParticleFilter, StartsUniformOverFreeCellsYawsAndTheScalePrior) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  p.initial_particles = p.max_particles = 5000;
  ParticleFilter pf(map, p, 3);
  ASSERT_EQ(pf.size(), 5000u);
  double yaw_c = 0.0, yaw_s = 0.0, below_half = 0.0;
  for (std::size_t i = 0; i < pf.size(); ++i) {
    EXPECT_TRUE(map.is_free({static_cast<int>(std::floor(pf.y_cells()[i])), static_cast<int>(std::floor(pf.x_cells()[i]))}));
    const double s = std::exp(pf.log_scale()[i]);
    EXPECT_GE(s, 0.2 - 1e-6);
    EXPECT_LE(s, 1.0 + 1e-6);
    below_half += s < std::sqrt(0.2) ? 1.0 : 0.0;  // the log-uniform prior's median
    yaw_c += std::cos(pf.yaw_rad()[i]);
    yaw_s += std::sin(pf.yaw_rad()[i]);
  }
  EXPECT_NEAR(below_half / 5000.0, 0.5, 0.03);
  EXPECT_LT(std::hypot(yaw_c, yaw_s) / 5000.0, 0.05);
  EXPECT_FALSE(pf.estimate().confident);
}

TEST(ParticleFilter, PredictMovesEachParticleByItsOwnScale) {
  ParticleFilterParams p;
  p.alpha1 = p.alpha2 = p.alpha3 = p.alpha4 = 0.0;
  p.scale_drift_per_sqrt_m = 0.0;
  p.initial_particles = p.min_particles = p.max_particles = 10;
  ParticleFilter pf(room(), p, 1);
  pf.reset_gaussian(6.5, 5.5, kPi / 2.0, 0.5, 0.0, 0.0, 0.0);  // facing north
  pf.predict(Pose2(1.0, 0.0, 0.0));                            // 1 m forward = 2 cells
  EXPECT_NEAR(pf.x_cells()[0], 6.5, 1e-5);
  EXPECT_NEAR(pf.y_cells()[0], 3.5, 1e-5);
  pf.predict(Pose2(0.0, 0.0, kPi / 2.0));  // turn left: now west
  pf.predict(Pose2(0.5, 0.0, 0.0));
  EXPECT_NEAR(pf.x_cells()[0], 5.5, 1e-5);
  EXPECT_NEAR(yaw_error(pf.yaw_rad()[0], kPi), 0.0, 1e-5);
  // Backwards is a reverse, not a half turn.
  pf.predict(Pose2(-0.5, 0.0, 0.0));
  EXPECT_NEAR(pf.x_cells()[0], 6.5, 1e-5);
  EXPECT_NEAR(yaw_error(pf.yaw_rad()[0], kPi), 0.0, 1e-5);
}

TEST(ParticleFilter, PredictSpreadsTheParticlesAsTheNoiseModelSays) {
  ParticleFilterParams p;
  p.alpha1 = p.alpha2 = p.alpha4 = 0.0;
  p.alpha3 = 0.01;  // std of the drive = 0.1 x distance
  p.scale_drift_per_sqrt_m = 0.0;
  p.initial_particles = p.max_particles = 4000;
  ParticleFilter pf(room(), p, 2);
  pf.reset_gaussian(2.5, 1.5, 0.0, 0.25, 0.0, 0.0, 0.0);
  pf.predict(Pose2(1.0, 0.0, 0.0));  // 4 cells east, std 0.4 cells
  double m = 0.0, m2 = 0.0;
  for (const float x : pf.x_cells()) {
    m += x;
    m2 += static_cast<double>(x) * x;
  }
  m /= 4000.0;
  EXPECT_NEAR(m, 6.5, 0.03);
  EXPECT_NEAR(std::sqrt(m2 / 4000.0 - m * m), 0.4, 0.03);
}

TEST(ParticleFilter, AScanWithNoReturnChangesNoWeight) {
  ParticleFilter pf(room(), ParticleFilterParams{}, 1);
  const std::vector<double> before(pf.weights().begin(), pf.weights().end());
  Scan scan;
  scan.angles_rad = {0.0f, 0.5f, 1.0f};
  scan.ranges_m = {std::nanf(""), 0.0f, 99.0f};
  const MeasureResult r = pf.measure(scan);
  EXPECT_EQ(r.beams_used, 0);
  EXPECT_EQ(std::vector<double>(pf.weights().begin(), pf.weights().end()), before);
}

TEST(ParticleFilter, TheTruePoseOutweighsAWrongOne) {
  const CoarseMap map = room();
  for (const auto model : {ParticleMeasurement::kLikelihoodField, ParticleMeasurement::kPatchMse}) {
    ParticleFilterParams p;
    p.measurement = model;
    p.initial_particles = p.min_particles = p.max_particles = 4;
    ParticleFilter pf(map, p, 1);
    const Scan scan = raycast_scan(map, 9.5, 2.5, 0.3, 0.4);
    // One particle at the truth; one at the wrong yaw; one at the wrong place; one at half the scale.
    pf.reset_gaussian(9.5, 2.5, 0.3, 0.4, 0.0, 0.0, 0.0);
    pf.measure(scan);
    const double truth_alone = pf.weights()[0];
    EXPECT_NEAR(truth_alone, 0.25, 1e-9);  // all four at the truth: equal weights
    // Place the others by predicting them away is not possible per particle, so compare runs.
    auto weight_of = [&](double x, double y, double yaw, double s) {
      ParticleFilter one(map, p, 1);
      one.reset_gaussian(x, y, yaw, s, 0.0, 0.0, 0.0);
      return one.measure(scan).log_mean_likelihood;
    };
    const double truth = weight_of(9.5, 2.5, 0.3, 0.4);
    EXPECT_GT(truth, weight_of(9.5, 2.5, 0.3 + kPi / 2.0, 0.4) + 1.0) << static_cast<int>(model);
    EXPECT_GT(truth, weight_of(2.5, 8.5, 0.3, 0.4) + 1.0) << static_cast<int>(model);
    EXPECT_GT(truth, weight_of(9.5, 2.5, 0.3, 0.2) + 1.0) << static_cast<int>(model);
    EXPECT_GT(truth, weight_of(9.5, 2.5, 0.3, 0.8) + 1.0) << static_cast<int>(model);
  }
}

// A coarse wall is drawn where any of it is: a return up to wall_depth_cells inside a drawn
// wall is on its face, one short of the wall in free space is not.
TEST(ParticleFilter, AReturnInsideADrawnWallScoresAsOnItsFace) {
  const CoarseMap map = from_rows({"########", "#......#", "#......#", "#......#", "########"});
  Scan scan;
  scan.angles_rad = {0.0f};
  scan.ranges_m = {1.0f};  // one beam straight ahead (east), 2.5 cells at 0.4 m per cell
  ParticleFilterParams p;
  p.initial_particles = p.min_particles = p.max_particles = 10;
  const ParticleFilter pf(map, p, 1);
  // The east wall's face is at x = 7. Robot at x: the return ends at x + 2.5.
  const double on_face = pf.scan_log_likelihood(scan, 4.5, 2.5, 0.0, 0.4);
  const double inside = pf.scan_log_likelihood(scan, 5.3, 2.5, 0.0, 0.4);   // ends 0.8 inside
  const double short_of = pf.scan_log_likelihood(scan, 3.7, 2.5, 0.0, 0.4); // ends 0.8 short
  EXPECT_NEAR(inside, on_face, 0.05);
  EXPECT_LT(short_of, on_face - 1.0);
  p.wall_depth_cells = 0.0;  // a drawn wall taken as exact: inside costs as much as short of it
  const ParticleFilter exact(map, p, 1);
  EXPECT_LT(exact.scan_log_likelihood(scan, 5.3, 2.5, 0.0, 0.4), on_face - 1.0);
  EXPECT_EQ(pf.scan_log_likelihood(Scan{}, 4.5, 2.5, 0.0, 0.4), 0.0) << "no return, no evidence";
}

// Returns that no particle explains, a minority of the scan, are clutter the map does not draw:
// their ends leave the weights alone but still count in the recovery's fit. When most of the
// scan is unexplained the pose is lost, and nothing is skipped.
TEST(ParticleFilter, SkipsTheEndsOfClutterTheMapDoesNotDrawButNotOfALostPose) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  p.initial_particles = p.min_particles = p.max_particles = 2000;
  p.scale_min_m_per_cell = p.scale_max_m_per_cell = 0.4;
  ParticleFilterParams no_skip = p;
  no_skip.beam_skip_threshold = 0.0;
  // In the open, at least 2 cells from every wall; 180 beams of which 60 are used (every third).
  Scan cluttered = raycast_scan(map, 9.5, 3.0, 0.2, 0.4, 180);
  for (std::size_t k = 0; k < cluttered.ranges_m.size(); k += 15) cluttered.ranges_m[k] = 0.3f;  // 12 legs
  auto converged = [](const ParticleFilterParams& q) {
    auto pf = std::make_unique<ParticleFilter>(room(), q, 1);
    pf->reset_gaussian(9.5, 3.0, 0.2, 0.4, 0.05, 0.02, 0.0);
    return pf;
  };
  auto skip = converged(p), plain = converged(no_skip);
  const MeasureResult r = skip->measure(cluttered);
  const MeasureResult r0 = plain->measure(cluttered);
  EXPECT_EQ(r.beams_used, 60);
  EXPECT_GE(r.beams_skipped, 12);
  EXPECT_LE(r.beams_skipped, 14);
  EXPECT_EQ(r0.beams_skipped, 0);
  EXPECT_GT(r.log_mean_likelihood, r0.log_mean_likelihood + 1.0) << "the legs' ends left out of the weights";
  EXPECT_NEAR(skip->log_fit_slow(), plain->log_fit_slow(), 1e-3) << "the fit scores every end";
  // Carried to the corridor's far end: most returns unexplained, none skipped.
  auto lost = converged(p);
  EXPECT_EQ(lost->measure(raycast_scan(map, 11.5, 7.5, kPi, 0.4, 180)).beams_skipped, 0);
}

TEST(ParticleFilter, SeedingFromOneScanPutsTheParticlesWhereItFitsAndAllocatesNothing) {
  const CoarseMap map = room();
  ParticleFilterParams p;  // the scale unknown in 0.2-1.0 m per cell
  p.initial_particles = p.max_particles = 20000;
  ParticleFilter pf(map, p, 2);
  ASSERT_GT(pf.seed_grid().poses, 0u);
  EXPECT_EQ(pf.seed_grid().per_cell_side, p.seed_per_cell_side);
  const Truth t{9.3, 2.6, 0.3};
  const Scan scan = raycast_scan(map, t.x, t.y, t.yaw, 0.4);
  auto near_truth = [&] {
    std::size_t n = 0;
    for (std::size_t i = 0; i < pf.size(); ++i) {
      n += std::hypot(pf.x_cells()[i] - t.x, pf.y_cells()[i] - t.y) < 1.0 && yaw_error(pf.yaw_rad()[i], t.yaw) < 0.26 &&
                   std::abs(std::exp(pf.log_scale()[i]) / 0.4 - 1.0) < 0.1
               ? 1
               : 0;
    }
    return static_cast<double>(n) / static_cast<double>(pf.size());
  };
  const double uniform_share = near_truth();
  const std::size_t before = testing::g_allocations_on_this_thread;
  const MeasureResult r = pf.seed_from_scan(scan);
  EXPECT_EQ(testing::g_allocations_on_this_thread, before);
  EXPECT_GT(r.beams_used, 0);
  EXPECT_EQ(pf.size(), p.initial_particles);
  EXPECT_NEAR(pf.log_fit_slow(), r.log_mean_likelihood, 1e-12);
  // A uniform start has a fraction of a percent there; the seeded one many times that.
  // A uniform start has a few in ten thousand there; the seeded one over ten times as many (the
  // grid's likelihood is tempered: one scan of a room fits a wrong scale at other places too).
  EXPECT_LT(uniform_share, 0.002);
  EXPECT_GT(near_truth(), 10.0 * uniform_share);
  // Every particle stands in a free cell, within the scale prior.
  for (std::size_t i = 0; i < pf.size(); ++i) {
    ASSERT_TRUE(map.is_free({static_cast<int>(std::floor(pf.y_cells()[i])), static_cast<int>(std::floor(pf.x_cells()[i]))}));
    ASSERT_GE(std::exp(pf.log_scale()[i]), 0.2 - 1e-5);
    ASSERT_LE(std::exp(pf.log_scale()[i]), 1.0 + 1e-5);
  }
}

TEST(ParticleFilter, SeedingWithNoReturnOrSwitchedOffIsAUniformStart) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  p.initial_particles = p.max_particles = 2000;
  const Scan scan = raycast_scan(map, 9.3, 2.6, 0.3, 0.4);
  Scan blind;
  blind.angles_rad = {0.0f, 1.0f};
  blind.ranges_m = {std::nanf(""), 0.0f};
  auto xs = [](const ParticleFilter& f) { return std::vector<float>(f.x_cells().begin(), f.x_cells().end()); };
  ParticleFilter uniform(map, p, 4);
  uniform.reset_uniform();
  ParticleFilter no_return(map, p, 4);
  EXPECT_EQ(no_return.seed_from_scan(blind).beams_used, 0);
  EXPECT_EQ(xs(no_return), xs(uniform));
  p.seed_per_cell_side = 0;
  ParticleFilter off(map, p, 4);
  EXPECT_EQ(off.seed_grid().poses, 0u);
  EXPECT_EQ(off.seed_from_scan(scan).beams_used, 0);
  EXPECT_EQ(xs(off), xs(uniform));
}

TEST(ParticleFilter, TheSeedingGridIsCoarsenedToItsBudget) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  p.initial_particles = p.max_particles = 1000;
  const ParticleFilter full(map, p, 1);
  p.seed_max_poses = full.seed_grid().poses / 3;
  const ParticleFilter coarse(map, p, 1);
  EXPECT_LE(coarse.seed_grid().poses, p.seed_max_poses);
  EXPECT_GT(coarse.seed_grid().poses, 0u);
  EXPECT_LT(coarse.seed_grid().per_cell_side, full.seed_grid().per_cell_side);
  // The hint (one scale) needs one scale step; the 0.2-1.0 prior at 0.1 in log needs 17.
  EXPECT_EQ(full.seed_grid().scale_steps, 17);
  p.scale_min_m_per_cell = p.scale_max_m_per_cell = 0.4;
  EXPECT_EQ(ParticleFilter(map, p, 1).seed_grid().scale_steps, 1);
}

TEST(ParticleFilter, LocalizesFromAUniformStartAndFindsTheScale) {
  const CoarseMap map = room();
  int localized = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ParticleFilter pf(map, ParticleFilterParams{}, seed);
    std::mt19937 rng(static_cast<unsigned>(seed));
    Truth t{2.5 + static_cast<double>(seed), 1.5, 0.2 * static_cast<double>(seed)};
    const ParticleEstimate e = run(pf, map, t, 0.4, 120, rng);
    const bool ok = e.confident && std::hypot(e.best.x_cells - t.x, e.best.y_cells - t.y) < 1.0 &&
                    yaw_error(e.best.yaw_rad, t.yaw) < 15.0 * kPi / 180.0 &&
                    std::abs(e.best.scale_m_per_cell / 0.4 - 1.0) < 0.1;
    localized += ok ? 1 : 0;
    EXPECT_LT(pf.size(), ParticleFilterParams{}.max_particles) << "KLD sampling kept every particle";
  }
  EXPECT_GE(localized, 4);
}

TEST(ParticleFilter, InjectsParticlesAndRelocalizesAfterAKidnapping) {
  const CoarseMap map = room();
  int recovered = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    ParticleFilterParams p;
    p.initial_particles = p.max_particles = 20000;  // it starts converged: a recovery's count
    ParticleFilter pf(map, p, seed);
    std::mt19937 rng(static_cast<unsigned>(seed));
    Truth t{4.5, 1.5, 0.0};
    pf.reset_gaussian(t.x, t.y, t.yaw, 0.4, 0.1, 0.05, 0.02);  // converged at the truth
    run(pf, map, t, 0.4, 10, rng);
    t = Truth{10.5, 8.5, kPi};  // carried to the corridor, turned round
    std::size_t injected = 0;
    std::normal_distribution<double> g(0.0, 1.0);
    for (int k = 0; k < 150; ++k) {
      const Pose2 d = drive(map, t, 0.4);
      pf.predict(d);
      pf.measure(raycast_scan(map, t.x, t.y, t.yaw, 0.4, 180, 12.0, 0.02, &rng));
      injected += pf.resample().injected;
    }
    EXPECT_GT(injected, 0u);
    const ParticleEstimate e = pf.estimate();
    recovered += e.confident && std::hypot(e.best.x_cells - t.x, e.best.y_cells - t.y) < 1.0 &&
                 yaw_error(e.best.yaw_rad, t.yaw) < 15.0 * kPi / 180.0;
  }
  EXPECT_GE(recovered, 2);
}

TEST(ParticleFilter, AKidnappingEndsConfidenceAtTheFirstScanAfterIt) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  p.initial_particles = p.max_particles = 20000;
  ParticleFilter pf(map, p, 5);
  std::mt19937 rng(5);
  Truth t{4.5, 1.5, 0.0};
  pf.reset_gaussian(t.x, t.y, t.yaw, 0.4, 0.1, 0.05, 0.02);
  run(pf, map, t, 0.4, 40, rng);
  // Tracking: the fit holds, nothing is due for injection, and the estimate is confident.
  EXPECT_EQ(pf.injection_share(), 0.0);
  ASSERT_TRUE(pf.estimate().confident);
  t = Truth{10.5, 8.5, kPi};  // carried off; the particles still agree with each other
  const Pose2 d = drive(map, t, 0.4);
  pf.predict(d);
  pf.measure(raycast_scan(map, t.x, t.y, t.yaw, 0.4, 180, 12.0, 0.02, &rng));
  EXPECT_LT(pf.log_fit_fast(), pf.log_fit_slow() - 2.0);
  EXPECT_GT(pf.injection_share(), 0.5);
  EXPECT_FALSE(pf.estimate().confident) << "a tight cluster where the scan no longer fits is not a pose";
  EXPECT_GT(pf.resample().injected, 0u);
}

TEST(ParticleFilter, KldSamplingShrinksAConcentratedSetAndKeepsABroadOne) {
  const CoarseMap map = room();
  ParticleFilterParams p;
  ParticleFilter pf(map, p, 4);
  EXPECT_EQ(pf.resample(true).particles, p.max_particles);  // uniform: every bin is worth keeping
  pf.reset_gaussian(4.5, 1.5, 0.0, 0.4, 0.05, 0.02, 0.01);
  const ResampleResult r = pf.resample(true);
  EXPECT_LT(r.particles, 2000u);
  EXPECT_GE(r.particles, p.min_particles);
}

TEST(ParticleFilter, TheSameSeedGivesTheSameParticles) {
  const CoarseMap map = room();
  auto final_x = [&](std::uint64_t seed) {
    ParticleFilter pf(map, ParticleFilterParams{}, seed);
    std::mt19937 rng(7);
    Truth t{3.5, 1.5, 0.0};
    run(pf, map, t, 0.4, 20, rng);
    return std::vector<float>(pf.x_cells().begin(), pf.x_cells().end());
  };
  EXPECT_EQ(final_x(5), final_x(5));
  EXPECT_NE(final_x(5), final_x(6));
}

TEST(ParticleFilter, AnUpdateAllocatesNothing) {
  const CoarseMap map = room();
  for (const auto model : {ParticleMeasurement::kLikelihoodField, ParticleMeasurement::kPatchMse}) {
    ParticleFilterParams p;
    p.measurement = model;
    ParticleFilter pf(map, p, 1);
    std::mt19937 rng(1);
    Truth t{3.5, 1.5, 0.0};
    std::vector<Scan> scans;
    std::vector<Pose2> moves;
    for (int k = 0; k < 30; ++k) {
      moves.push_back(drive(map, t, 0.4));
      scans.push_back(raycast_scan(map, t.x, t.y, t.yaw, 0.4, 360));
    }
    const std::size_t before = testing::g_allocations_on_this_thread;
    bool resampled = false;
    for (std::size_t k = 0; k < scans.size(); ++k) {
      pf.predict(moves[k]);
      pf.measure(scans[k]);
      resampled = pf.resample().resampled || resampled;
      pf.estimate();
    }
    pf.reset_uniform();
    EXPECT_EQ(testing::g_allocations_on_this_thread, before);
    EXPECT_TRUE(resampled);
  }
}

}  // namespace
}  // namespace cmn
