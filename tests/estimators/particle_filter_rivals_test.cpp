// ParticleFilter::check_rivals: the window of recent scans scored over the seeding grid before an
// arrival (issue 12: a set that settled on a wrong place early keeps no particle at the truth).

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "estimators/particle_filter.hpp"
#include "tests/support/coarse_raycast.hpp"
#include "tests/support/map_text.hpp"
#include "tests/support/test_room.hpp"
#include "tests/support/validate_message.hpp"

namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn {
namespace {

using cmn::testing::raycast_scan;
constexpr double kPi = std::numbers::pi;
constexpr double kMetresPerCell = 0.4;

struct CellPose {
  double x, y, yaw;  // cells (x along columns, y down the rows), rad
};

// The odometry frame of these tests is the map's, in metres: x east, y north.
Pose2 odometry_of(const CellPose& p) { return Pose2(p.x * kMetresPerCell, -p.y * kMetresPerCell, p.yaw); }

ParticleFilterParams scale_known() {
  ParticleFilterParams p;
  p.scale_min_m_per_cell = p.scale_max_m_per_cell = kMetresPerCell;
  p.initial_particles = 2000;
  return p;
}

// A drive along the L-shaped room's north wall and down past the pillar, 0.5-0.8 m a step.
const std::vector<CellPose> kPath{{2.5, 1.5, 0.0},   {4.0, 1.5, 0.0},   {5.5, 1.5, 0.0},
                                  {7.0, 1.6, -0.5},  {8.0, 2.3, -1.0},  {8.5, 3.5, -1.4}};

void remember_path(ParticleFilter& pf, const CoarseMap& map, const std::vector<CellPose>& path) {
  for (const CellPose& p : path) pf.remember_scan(raycast_scan(map, p.x, p.y, p.yaw, kMetresPerCell), odometry_of(p));
}

ParticleEstimate estimate_at(const CellPose& p) {
  ParticleEstimate e;
  e.best.mass = 1.0;
  e.best.x_cells = p.x;
  e.best.y_cells = p.y;
  e.best.yaw_rad = p.yaw;
  e.best.scale_m_per_cell = kMetresPerCell;
  e.confident = true;
  return e;
}

double near_share(const ParticleFilter& pf, const CellPose& p) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < pf.size(); ++i) {
    n += std::hypot(pf.x_cells()[i] - p.x, pf.y_cells()[i] - p.y) < 1.0 &&
                 std::abs(wrap_angle_rad(pf.yaw_rad()[i] - p.yaw)) < 0.26
             ? 1
             : 0;
  }
  return static_cast<double>(n) / static_cast<double>(pf.size());
}

TEST(ParticleFilterRivals, TheTruthHasNoRivalWhereNoTwoPlacesLookAlike) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilter pf(map, scale_known(), 1);
  remember_path(pf, map, kPath);
  const RivalCheck r = pf.check_rivals(estimate_at(kPath.back()), odometry_of(kPath.back()), true);
  ASSERT_TRUE(r.checked);
  EXPECT_EQ(r.scans, static_cast<int>(kPath.size()));
  EXPECT_FALSE(r.contested);
  EXPECT_GT(r.estimate_log, r.rival_log + 5.0);  // six scans of twelve beams: the truth by far
  EXPECT_EQ(r.reseeded, 0u);
}

TEST(ParticleFilterRivals, AWrongEstimateIsContestedByThePlaceTheScansFit) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilter pf(map, scale_known(), 1);
  remember_path(pf, map, kPath);
  const CellPose wrong{10.5, 8.5, kPi};  // in the room's south corridor, facing west
  const RivalCheck r = pf.check_rivals(estimate_at(wrong), odometry_of(kPath.back()), false);
  ASSERT_TRUE(r.checked);
  EXPECT_TRUE(r.contested);
  const CellPose truth = kPath.back();
  EXPECT_LT(std::hypot(r.rival_x_cells - truth.x, r.rival_y_cells - truth.y), 0.5);
  EXPECT_LT(std::abs(wrap_angle_rad(r.rival_yaw_rad - truth.yaw)), 0.1);
  EXPECT_NEAR(r.rival_scale_m_per_cell, kMetresPerCell, 1e-6);
  EXPECT_EQ(r.reseeded, 0u);  // not asked to
}

TEST(ParticleFilterRivals, RivalsAreSoughtNearTheEstimatesScale) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilterParams p = scale_known();
  p.scale_min_m_per_cell = 0.2;
  p.scale_max_m_per_cell = 1.0;
  ParticleFilter pf(map, p, 1);
  remember_path(pf, map, kPath);
  const CellPose wrong{10.5, 8.5, kPi};
  const RivalCheck near = pf.check_rivals(estimate_at(wrong), odometry_of(kPath.back()), false);
  ASSERT_TRUE(near.contested);
  EXPECT_LT(std::hypot(near.rival_x_cells - kPath.back().x, near.rival_y_cells - kPath.back().y), 0.5);
  EXPECT_NEAR(near.rival_scale_m_per_cell, kMetresPerCell, 0.04);
  // An estimate at twice the scale: the truth's scale is outside its band, and so is no rival.
  ParticleEstimate coarse = estimate_at(wrong);
  coarse.best.scale_m_per_cell = 2.0 * kMetresPerCell;
  const RivalCheck far = pf.check_rivals(coarse, odometry_of(kPath.back()), false);
  ASSERT_TRUE(far.checked);
  ASSERT_TRUE(std::isfinite(far.rival_log));
  EXPECT_GE(far.rival_scale_m_per_cell, 2.0 * kMetresPerCell / p.rival_scale_ratio - 1e-6);
  EXPECT_LE(far.rival_scale_m_per_cell, 1.0 + 1e-6);
}

TEST(ParticleFilterRivals, ARoomThatLooksTheSameTurnedHalfRoundLeavesTheTruthContested) {
  const CoarseMap map = cmn::testing::mirror_room();
  ParticleFilterParams p = scale_known();
  p.rival_margin_nats = -0.5;  // the mirror fits exactly as well, up to the refinement's steps
  ParticleFilter pf(map, p, 1);
  const std::vector<CellPose> path{{2.5, 2.5, 0.0}, {4.0, 2.6, 0.0}, {5.5, 3.0, -0.3}};
  remember_path(pf, map, path);
  const RivalCheck r = pf.check_rivals(estimate_at(path.back()), odometry_of(path.back()), false);
  ASSERT_TRUE(r.checked);
  EXPECT_TRUE(r.contested);
  // The rival is the pose turned half round about the room's centre (6, 3.5).
  EXPECT_LT(std::hypot(r.rival_x_cells - (12.0 - 5.5), r.rival_y_cells - (7.0 - 3.0)), 0.5);
  EXPECT_LT(std::abs(wrap_angle_rad(r.rival_yaw_rad - (-0.3 + kPi))), 0.1);
}

TEST(ParticleFilterRivals, AContestedEstimateBringsTheRivalBackIntoTheFilter) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilterParams p = scale_known();
  ParticleFilter pf(map, p, 3);
  const CellPose wrong{10.5, 8.5, kPi};
  pf.reset_gaussian(wrong.x, wrong.y, wrong.yaw, kMetresPerCell, 0.1, 0.02, 0.0);
  ASSERT_TRUE(pf.estimate().confident);
  ASSERT_EQ(near_share(pf, kPath.back()), 0.0);
  remember_path(pf, map, kPath);
  const RivalCheck r = pf.check_rivals(pf.estimate(), odometry_of(kPath.back()), true);
  ASSERT_TRUE(r.contested);
  EXPECT_GE(pf.size(), p.rival_reseed_particles);
  EXPECT_EQ(r.reseeded, static_cast<std::size_t>(std::llround(p.rival_reseed_fraction * static_cast<double>(pf.size()))));
  // Most of the drawn share is at the truth, the kept rest where it was.
  const double drawn = static_cast<double>(r.reseeded) / static_cast<double>(pf.size());
  EXPECT_GT(near_share(pf, kPath.back()), 0.7 * drawn);
  EXPECT_GT(near_share(pf, wrong), 0.9 * (1.0 - drawn));
  // With half drawn, the wrong cluster no longer holds the mass to be confident.
  ParticleFilterParams half = p;
  half.rival_reseed_fraction = 0.5;
  ParticleFilter pf_half(map, half, 3);
  pf_half.reset_gaussian(wrong.x, wrong.y, wrong.yaw, kMetresPerCell, 0.1, 0.02, 0.0);
  remember_path(pf_half, map, kPath);
  ASSERT_TRUE(pf_half.check_rivals(pf_half.estimate(), odometry_of(kPath.back()), true).contested);
  EXPECT_GT(near_share(pf_half, kPath.back()), 0.3);
  EXPECT_FALSE(pf_half.estimate().confident);
  double sum = 0.0;
  for (const double w : pf.weights()) sum += w;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

TEST(ParticleFilterRivals, TheWindowHoldsSpacedScansTheNewestAndNoEmptyOne) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilterParams p = scale_known();
  p.rival_window_spacing_m = 0.28;  // not a multiple of the 5 cm steps below
  ParticleFilter pf(map, p, 1);
  EXPECT_FALSE(pf.check_rivals(estimate_at(kPath[0]), odometry_of(kPath[0]), false).checked);  // empty
  // Ten scans 5 cm apart along the wall: 0.45 m in all, the window's spacing 0.3 m.
  for (int k = 0; k < 10; ++k) {
    const CellPose at{2.5 + k * 0.125, 1.5, 0.0};
    pf.remember_scan(raycast_scan(map, at.x, at.y, at.yaw, kMetresPerCell), odometry_of(at));
  }
  EXPECT_EQ(pf.check_rivals(estimate_at({3.625, 1.5, 0.0}), odometry_of({3.625, 1.5, 0.0}), false).scans, 3);
  // A scan with no return is not remembered.
  Scan blind = raycast_scan(map, 5.5, 5.5, 0.0, kMetresPerCell);
  for (float& r : blind.ranges_m) r = std::numeric_limits<float>::infinity();
  pf.remember_scan(blind, odometry_of({9.0, 5.5, 0.0}));
  EXPECT_EQ(pf.check_rivals(estimate_at({3.625, 1.5, 0.0}), odometry_of({3.625, 1.5, 0.0}), false).scans, 3);
  // Scans 0.32 m apart fill it to its size, the oldest dropped.
  for (int k = 0; k < 12; ++k) {
    const CellPose at{1.5 + k * 0.8, 5.5, 0.0};
    pf.remember_scan(raycast_scan(map, at.x, at.y, at.yaw, kMetresPerCell), odometry_of(at));
  }
  EXPECT_EQ(pf.check_rivals(estimate_at({10.3, 5.5, 0.0}), odometry_of({10.3, 5.5, 0.0}), false).scans,
            p.rival_window_scans);
  pf.forget_scans();
  EXPECT_FALSE(pf.check_rivals(estimate_at(kPath[0]), odometry_of(kPath[0]), false).checked);
}

TEST(ParticleFilterRivals, OffWhenTheWindowHasNoScansAndAllocationFreeWhenOn) {
  const CoarseMap map = cmn::testing::l_room();
  ParticleFilterParams off = scale_known();
  off.rival_window_scans = 0;
  ParticleFilter pf_off(map, off, 1);
  remember_path(pf_off, map, kPath);
  EXPECT_FALSE(pf_off.check_rivals(estimate_at({10.5, 8.5, kPi}), odometry_of(kPath.back()), true).checked);

  ParticleFilter pf(map, scale_known(), 1);
  std::vector<Scan> scans;
  for (const CellPose& p : kPath) scans.push_back(raycast_scan(map, p.x, p.y, p.yaw, kMetresPerCell));
  const ParticleEstimate wrong = estimate_at({10.5, 8.5, kPi});
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (std::size_t k = 0; k < kPath.size(); ++k) pf.remember_scan(scans[k], odometry_of(kPath[k]));
  const RivalCheck r = pf.check_rivals(wrong, odometry_of(kPath.back()), true);
  EXPECT_EQ(testing::g_allocations_on_this_thread, before);
  EXPECT_TRUE(r.contested);
  EXPECT_GT(r.reseeded, 0u);
}

TEST(ParticleFilterRivals, ParamsNameTheFieldThatIsOutOfRange) {
  const auto message = [](auto change) { return cmn::testing::validate_message<ParticleFilterParams>(change); };
  EXPECT_NE(message([](auto& p) { p.rival_window_scans = 65; }).find("rival_window_scans"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_window_spacing_m = -1.0; }).find("rival_window_spacing_m"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_beams_per_scan = 0; }).find("rival_beams_per_scan"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_margin_nats = std::nan(""); }).find("rival_margin_nats"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_margin_per_misfit = -1.0; }).find("rival_margin_per_misfit"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_distinct_cells = 0.0; }).find("rival_distinct_cells"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_scale_ratio = 0.9; }).find("rival_scale_ratio"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_candidates = 0; }).find("rival_candidates"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_reseed_fraction = 1.5; }).find("rival_reseed_fraction"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.rival_reseed_particles = 0; }).find("rival_reseed_particles"), std::string::npos);
  EXPECT_EQ(message([](auto&) {}), "accepted");
}

}  // namespace
}  // namespace cmn
