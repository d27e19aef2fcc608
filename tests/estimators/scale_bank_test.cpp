#include "estimators/scale_bank.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/registration.hpp"
#include "estimators/map_io/world_map.hpp"
#include "hal/sim/world_sim.hpp"
#include "tests/support/map_text.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;

const std::string kHouse = std::string(CMN_SOURCE_DIR) + "/configs/maps/aws_small_house.yaml";

DbfParams filter_params() {
  DbfParams p;
  p.gamma = 3.0;
  p.patch_cells = 5;
  p.subcells = 3;
  return p;
}

LocalOccupancyParams grid_at(double cell_m) { return {128, 5 * cell_m / 128}; }

ScaleBankParams range(double lo, double hi) {
  ScaleBankParams p;
  p.min_m_per_cell = lo;
  p.max_m_per_cell = hi;
  return p;
}

Scan ring_scan(double radius_m) {
  Scan s;
  for (int i = 0; i < 360; ++i) {
    s.angles_rad.push_back(static_cast<float>(i * std::numbers::pi / 180.0));
    s.ranges_m.push_back(static_cast<float>(radius_m * (1.0 + 0.3 * std::sin(3.0 * i * std::numbers::pi / 180.0))));
  }
  return s;
}

std::vector<double> fine(const DiscreteBayesFilter& f) {
  std::vector<double> out;
  for (int l = 0; l < f.layers(); ++l) {
    const auto b = f.fine_belief(l);
    out.insert(out.end(), b.begin(), b.end());
  }
  return out;
}

const CoarseMap kRoom = from_rows({
    "############",
    "#..........#",
    "#..........#",
    "#...##.....#",
    "#..........#",
    "#.......#..#",
    "############",
});

TEST(ScaleBank, OneScaleIsExactlyOneFilterAtThatCellSize) {
  ScaleBank bank(kRoom, filter_params(), range(0.4, 0.4), grid_at(0.4), 0.4, {});
  ASSERT_EQ(bank.layers(), 1);
  DiscreteBayesFilter plain(kRoom, filter_params());
  LocalOccupancy grid(grid_at(0.4));
  const Scan scan = ring_scan(1.1);
  for (int i = 0; i < 3; ++i) {
    bank.measure(scan);
    scan_to_local_occupancy(scan, {}, grid);
    plain.measure(grid);
    bank.predict_travel(0.37, 0.03);
    plain.predict_travel(0.37 / 0.4, 0.03);
    bank.predict_turn(Turn::kLeft);
    plain.predict_turn(Turn::kLeft);
  }
  EXPECT_EQ(fine(bank.marginal()), fine(plain));
  EXPECT_DOUBLE_EQ(bank.estimate().x_m_per_cell, 0.4);
  EXPECT_DOUBLE_EQ(bank.estimate().x_log_spread, 0.0);
}

TEST(ScaleBank, LayersAreLogSpacedOverTheRangeAndPerAxisKeepsTheAspectBound) {
  const ScaleBank iso(kRoom, filter_params(), range(0.2, 0.8), grid_at(0.4), 0.4, {});
  // ln 4 / ln 1.15 = 9.9: 10 steps, 11 layers, both ends included.
  ASSERT_EQ(iso.layers(), 11);
  EXPECT_DOUBLE_EQ(iso.layer_x_m_per_cell(0), 0.2);
  EXPECT_NEAR(iso.layer_x_m_per_cell(10), 0.8, 1e-12);
  for (int k = 1; k < iso.layers(); ++k) {
    EXPECT_NEAR(iso.layer_x_m_per_cell(k) / iso.layer_x_m_per_cell(k - 1), std::pow(4.0, 0.1), 1e-12);
    EXPECT_EQ(iso.layer_x_m_per_cell(k), iso.layer_y_m_per_cell(k));
    EXPECT_NEAR(iso.weight(k), 1.0 / 11, 1e-12) << "a flat prior in log scale";
  }
  ScaleBankParams p = range(0.3, 0.6);
  p.per_axis = true;
  p.max_aspect = 0.3;
  const ScaleBank axes(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
  int anisotropic = 0;
  for (int k = 0; k < axes.layers(); ++k) {
    const double aspect = axes.layer_x_m_per_cell(k) / axes.layer_y_m_per_cell(k);
    EXPECT_LE(std::abs(std::log(aspect)), std::log(1.3) + 1e-9);
    anisotropic += aspect != 1.0 ? 1 : 0;
  }
  // 6 steps per axis (ln 2 / ln 1.15 = 4.96 -> 5 steps): 6 isotropic, and 2 x (5 + 4) one or two
  // steps (1.149, 1.32) apart, of which the two-step ones exceed 1.3.
  EXPECT_EQ(axes.layers(), 6 + 2 * 5);
  EXPECT_EQ(anisotropic, 10);
}

TEST(ScaleBank, APriorHintWeighsTheLayersNearIt) {
  ScaleBankParams p = range(0.2, 0.8);
  p.prior_m_per_cell = 0.4;
  const ScaleBank bank(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
  int best = 0;
  for (int k = 1; k < bank.layers(); ++k)
    if (bank.weight(k) > bank.weight(best)) best = k;
  EXPECT_NEAR(bank.layer_x_m_per_cell(best), 0.4, 0.03);
  EXPECT_GT(bank.weight(best), 3 * bank.weight(0));
}

TEST(ScaleBank, WeightsMoveByTheEvidenceToThePowerBeta) {
  ScaleBankParams p = range(0.3, 0.6);
  p.ratio = 2.0;  // two layers
  p.evidence_exponent = 0.5;
  p.prune_below = 0.0;
  ScaleBank bank(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
  ASSERT_EQ(bank.layers(), 2);
  bank.measure(ring_scan(1.0));
  const double e0 = bank.layer(0).last_log_evidence(), e1 = bank.layer(1).last_log_evidence();
  ASSERT_NE(e0, e1);
  EXPECT_NEAR(std::log(bank.weight(0) / bank.weight(1)), 0.5 * (e0 - e1), 1e-9);
  EXPECT_NEAR(bank.weight(0) + bank.weight(1), 1.0, 1e-12);
}

TEST(ScaleBank, TheMarginalIsTheWeightedSumOfTheLayers) {
  ScaleBankParams p = range(0.3, 0.6);
  p.prune_below = 0.0;
  ScaleBank bank(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
  bank.measure(ring_scan(0.9));
  bank.predict_travel(0.5, 0.03);
  bank.measure(ring_scan(1.3));
  const auto m = bank.marginal().fine_belief(0);
  for (std::size_t i = 0; i < m.size(); i += 7) {
    double expected = 0.0;
    for (int k = 0; k < bank.layers(); ++k) expected += bank.weight(k) * bank.layer(k).fine_belief(0)[i];
    ASSERT_NEAR(m[i], expected, 1e-12) << "state " << i;
  }
}

TEST(ScaleBank, DriftFeedsTheNeighbouringScalesAndKeepsTheMass) {
  ScaleBankParams p = range(0.2, 0.8);
  p.drift_per_m = 0.1;
  p.prune_below = 0.0;
  p.wall_crossing_penalty = 1.0;  // the travel itself then leaves the weights alone
  ScaleBank bank(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
  // Concentrate the weight: many measurements of one scan at one place.
  for (int i = 0; i < 30; ++i) bank.measure(ring_scan(1.0));
  std::vector<double> before;
  for (int k = 0; k < bank.layers(); ++k) before.push_back(bank.weight(k));
  bank.predict_travel(1.0, 0.0);  // rho = 0.1
  double total = 0.0;
  for (int k = 0; k < bank.layers(); ++k) {
    total += bank.weight(k);
    const double prev = k > 0 ? before[static_cast<std::size_t>(k - 1)] : 0.0;
    const double next = k + 1 < bank.layers() ? before[static_cast<std::size_t>(k + 1)] : 0.0;
    const int n = (k > 0) + (k + 1 < bank.layers());
    EXPECT_NEAR(bank.weight(k), (1 - n * 0.1) * before[static_cast<std::size_t>(k)] + 0.1 * (prev + next), 1e-12);
  }
  EXPECT_NEAR(total, 1.0, 1e-12);
  ScaleBankParams still = p;
  still.drift_per_m = 0.0;
  ScaleBank fixed(kRoom, filter_params(), still, grid_at(0.4), 0.4, {});
  for (int i = 0; i < 30; ++i) fixed.measure(ring_scan(1.0));
  std::vector<double> w;
  for (int k = 0; k < fixed.layers(); ++k) w.push_back(fixed.weight(k));
  fixed.predict_travel(1.0, 0.0);
  for (int k = 0; k < fixed.layers(); ++k) EXPECT_NEAR(fixed.weight(k), w[static_cast<std::size_t>(k)], 1e-12);
}

TEST(ScaleBank, PrunedLayersCostNothingUntilAResetRevivesThem) {
  ScaleBank bank(kRoom, filter_params(), range(0.2, 0.8), grid_at(0.4), 0.4, {});
  for (int i = 0; i < 40; ++i) bank.measure(ring_scan(1.0));
  EXPECT_LT(bank.active_layers(), bank.layers());
  for (int k = 0; k < bank.layers(); ++k) EXPECT_TRUE(bank.weight(k) == 0.0 || bank.weight(k) >= 1e-3);
  bank.reset();
  EXPECT_EQ(bank.active_layers(), bank.layers());
}

TEST(ScaleBank, RejectsBadParametersNamingThem) {
  const auto fails = [](ScaleBankParams p, const std::string& what) {
    try {
      ScaleBank(kRoom, filter_params(), p, grid_at(0.4), 0.4, {});
      ADD_FAILURE() << "accepted a bad " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails(range(0.0, 1.0), "min_m_per_cell");
  fails(range(0.5, 0.4), "max_m_per_cell");
  ScaleBankParams p = range(0.2, 1.0);
  p.ratio = 1.0;
  fails(p, "ratio");
  p = range(0.2, 1.0);
  p.evidence_exponent = 0.0;
  fails(p, "evidence_exponent");
  p = range(0.2, 1.0);
  p.drift_per_m = -0.1;
  fails(p, "drift_per_m");
  p = range(0.01, 100.0);
  p.ratio = 1.01;
  fails(p, "layers");
  EXPECT_THROW(ScaleBank(kRoom, filter_params(), range(0.2, 1.0), grid_at(0.4), 0.4, {}).predict_travel(-1.0, 0.03),
               std::invalid_argument);
}

// A robot drives through the AWS small house (coarse map derived at `cell_m`, or the world
// stretched along x by `stretch_x`), turning at walls; the bank sees only its scans and
// odometry. Returns the bank's final estimate.
ScaleEstimate drive_and_estimate(double cell_m, const ScaleBankParams& p, std::uint64_t seed, double stretch_x = 1.0) {
  WorldMap world = load_world_map(kHouse);
  DeriveParams dp;
  dp.cell_size_m = cell_m;
  const DerivedMap dm = derive_coarse_map(world, dp);
  if (stretch_x != 1.0) {  // the same image, each column repeated: the world is wider than the map says
    WorldMap wide = world;
    wide.width = static_cast<int>(std::lround(world.width * stretch_x));
    wide.cells.assign(static_cast<std::size_t>(wide.width) * wide.height, world.cells[0]);
    for (int r = 0; r < wide.height; ++r)
      for (int c = 0; c < wide.width; ++c)
        wide.cells[static_cast<std::size_t>(r) * wide.width + c] =
            world.cells[static_cast<std::size_t>(r) * world.width + std::min(world.width - 1, static_cast<int>(c / stretch_x))];
    world = wide;
  }
  SimParams sp;
  sp.lidar.range_noise_sigma_m = 0.02;
  WorldSim sim(world, sp, seed);
  std::mt19937_64 rng(seed);
  sim.set_pose(sim.sample_free_pose(rng));
  // Face a cardinal direction: the filter's four headings.
  sim.pivot(-sim.pose().yaw_rad + std::round(sim.pose().yaw_rad / (std::numbers::pi / 2)) * (std::numbers::pi / 2));
  ScaleBank bank(dm.map.with_unknown_as(UnknownPolicy::kAsOccupied), filter_params(), p, grid_at(0.4), 0.4, {});
  Scan scan;
  for (int step = 0; step < 150; ++step) {
    sim.scan(scan);
    bank.measure(scan);
    const MoveResult m = sim.forward(0.35);
    if (m.distance_m < 0.1) {
      sim.pivot(std::numbers::pi / 2);
      bank.predict_turn(Turn::kLeft);
    } else {
      bank.predict_travel(m.distance_m, 0.03);
    }
  }
  return bank.estimate();
}

TEST(ScaleBank, FindsTheCellSizeOfARealHouseFromScansAndOdometry) {
  for (const double cell_m : {0.3, 0.5, 0.7}) {
    int within = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const ScaleEstimate e = drive_and_estimate(cell_m, range(0.2, 1.0), seed);
      within += std::abs(e.x_m_per_cell / cell_m - 1.0) <= 0.1 ? 1 : 0;
      SCOPED_TRACE("cell " + std::to_string(cell_m) + " seed " + std::to_string(seed) + ": estimate " +
                   std::to_string(e.x_m_per_cell));
    }
    EXPECT_GE(within, 2) << "cell " << cell_m << ": the estimate within 10% in at least 2 of 3 drives";
  }
}

// A room 3 cells wide and 5 tall whose cells are 0.3 m along the columns and 0.4 m along the
// rows: 0.9 m x 2.0 m, the robot in the middle. Of the four (sx, sy) layers only (0.3, 0.4) puts
// every wall on a cell border, whether the robot faces east (forward along the columns) or north
// (forward along the rows, the scan drawn per axis the other way round), so it must win. (In a
// room as many cells wide as tall, (0.4, 0.3) facing the other way would explain it as well.)
// Also what the bank does not do: the first scan alone favours (0.4, 0.4), see below.
Scan rectangle_scan(double half_forward_m, double half_left_m) {
  Scan s;
  for (int i = 0; i < 720; ++i) {
    const double a = i * std::numbers::pi / 360.0;
    const double c = std::abs(std::cos(a)), sn = std::abs(std::sin(a));
    const double r = std::min(c > 1e-9 ? half_forward_m / c : 1e9, sn > 1e-9 ? half_left_m / sn : 1e9);
    s.angles_rad.push_back(static_cast<float>(a));
    s.ranges_m.push_back(static_cast<float>(r));
  }
  return s;
}

TEST(ScaleBank, PerAxisLayersDrawTheScanAtEachAxissScale) {
  const CoarseMap room = from_rows(
      {"#######", "#######", "##...##", "##...##", "##...##", "##...##", "##...##", "#######", "#######"});
  ScaleBankParams p = range(0.3, 0.4);
  p.per_axis = true;
  p.ratio = 1.34;
  p.max_aspect = 0.4;
  p.prune_below = 0.0;
  DbfParams f;
  f.patch_cells = 5;
  const auto best_layer = [&](const Scan& scan) {
    ScaleBank bank(room, f, p, grid_at(0.35), 0.35, {});
    EXPECT_EQ(bank.layers(), 4);
    // The first scan's evidence is an average over a uniform belief, which favours the scale whose
    // view looks like the typical place; repeated, it is the best place's that counts (the product
    // of the evidences tends to the largest likelihood's power), as it does once a robot drives.
    for (int i = 0; i < 12; ++i) bank.measure(scan);
    int best = 0;
    for (int k = 1; k < bank.layers(); ++k)
      if (bank.weight(k) > bank.weight(best)) best = k;
    return std::pair{bank.layer_x_m_per_cell(best), bank.layer_y_m_per_cell(best)};
  };
  // Facing east: forward is along the columns (0.9 m across), left along the rows (1.2 m).
  const auto east = best_layer(rectangle_scan(0.45, 1.0));
  EXPECT_DOUBLE_EQ(east.first, 0.3);
  EXPECT_DOUBLE_EQ(east.second, 0.4);
  // Facing north: forward is along the rows, left along the columns.
  const auto north = best_layer(rectangle_scan(1.0, 0.45));
  EXPECT_DOUBLE_EQ(north.first, 0.3);
  EXPECT_DOUBLE_EQ(north.second, 0.4);
}

}  // namespace
}  // namespace cmn
