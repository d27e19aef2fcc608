#include "estimators/discrete_bayes_filter.hpp"

#include <gtest/gtest.h>

#include "tests/support/map_text.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/counting_new.hpp"  // the one inclusion in cmn_tests
#include "tests/support/naive_dbf.hpp"

namespace cmn {
namespace {

using testing::naive_likelihood;
using testing::naive_robot_view;

constexpr std::array<Heading, 4> kHeadings = {Heading::kEast, Heading::kNorth, Heading::kWest,
                                              Heading::kSouth};

using cmn::testing::from_rows;

// Mostly free, with occupied and unknown cells anywhere, the border included.
CoarseMap random_map(int rows, int cols, std::mt19937& rng) {
  CoarseMap m(rows, cols);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double x = u(rng);
      m.set({r, c}, x < 0.25 ? Cell::kOccupied : x < 0.35 ? Cell::kUnknown : Cell::kFree);
    }
  m.set({rows / 2, cols / 2}, Cell::kFree);
  return m;
}

// kPartial: binary with unknown pixels, as a depth panorama has them: the left third of the grid
// (a blind side) and a fifth of the rest at random (holes).
enum class ObsKind { kSoft, kBinary, kPartial };

LocalOccupancy random_obs(int n, ObsKind kind, std::mt19937& rng) {
  LocalOccupancy o(LocalOccupancyParams{n, 0.01});
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (float& v : o.data()) v = kind == ObsKind::kSoft ? u(rng) : (u(rng) < 0.6f ? 1.0f : 0.0f);
  if (kind == ObsKind::kPartial)
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        if (c < n / 3 || u(rng) < 0.2f) o.set(r, c, kOccupancyUnknown);
  return o;
}

const char* obs_kind_name(ObsKind k) {
  return k == ObsKind::kSoft ? "_soft" : k == ObsKind::kBinary ? "_binary" : "_partial";
}

double sum(std::span<const double> v) {
  double s = 0.0;
  for (const double x : v) s += x;
  return s;
}

std::vector<double> flatten(const DiscreteBayesFilter& f) {
  std::vector<double> out;
  for (int l = 0; l < f.layers(); ++l) {
    const auto b = f.belief(l);
    out.insert(out.end(), b.begin(), b.end());
  }
  return out;
}

// --- Measurement -------------------------------------------------------------------------------

struct MeasureCase {
  int n;
  double gamma;
  ObsKind kind;
  bool binarize;
};

class DiscreteBayesFilterMeasure : public ::testing::TestWithParam<MeasureCase> {};

TEST_P(DiscreteBayesFilterMeasure, FastLikelihoodEqualsNaiveForEveryCellAndLayer) {
  const MeasureCase mc = GetParam();
  std::mt19937 rng(static_cast<unsigned>(1000 * mc.n + 10 * mc.gamma) + (mc.binarize ? 1 : 0));
  const CoarseMap map = random_map(7, 9, rng);
  const LocalOccupancy obs = random_obs(mc.n, mc.kind, rng);
  // Every patch size and saturation on the small grids; on the full-size grid (slow under the
  // sanitizers: 127 and 128 px) the plain and the default saturated 3x3, and a saturated 5x5.
  std::vector<std::pair<int, double>> variants = {{3, 1.0}, {3, 0.1}, {5, 0.1}};
  if (mc.n < 100) variants = {{3, 1.0}, {3, 0.35}, {3, 0.1}, {5, 1.0}, {5, 0.1}, {7, 1.0}, {7, 0.1}};
  for (const auto& [patch, saturation] : variants) {
  SCOPED_TRACE("patch_cells " + std::to_string(patch) + ", occupied_saturation " + std::to_string(saturation));
  DbfParams params;
  params.gamma = mc.gamma;
  params.binarize = mc.binarize;
  params.likelihood_floor = 1e-9;
  params.occupied_saturation = saturation;
  params.patch_cells = patch;

  DiscreteBayesFilter f(map, params);
  f.measure(obs);
  testing::NaiveBelief naive =
      testing::naive_uniform(map, {kHeadings.begin(), kHeadings.end()});
  testing::naive_measure(map, obs, params, naive);

  for (int l = 0; l < 4; ++l) {
    ASSERT_EQ(f.layer_heading(l), kHeadings[static_cast<std::size_t>(l)]);
    const std::vector<double> expected = naive_likelihood(map, obs, params, f.layer_heading(l));
    const auto got = f.likelihood(l);
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR(got[i], expected[i], 1e-9) << "layer " << l << " cell " << i;
    }
    const auto belief = f.belief(l);
    for (std::size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR(belief[i], naive.layers[static_cast<std::size_t>(l)][i], 1e-9);
    }
  }
  }
}

// A LiDAR sees a wall as occupied only from the wall outwards: a true occupied neighbour shows
// partly occupied. With saturation 0.25, a block a quarter occupied fully matches an occupied
// cell; with plain MSE (1) it costs three quarters of the block.
// The uniform evidence is the likelihood averaged over the free states scored, whatever the belief:
// it equals the evidence while the belief is uniform, and stays the map-wide average after.
TEST(DiscreteBayesFilterEvidence, UniformEvidenceIsTheMeanLikelihoodOverTheFreeStates) {
  std::mt19937 rng(11);
  const CoarseMap map = random_map(12, 15, rng);
  for (const int subcells : {1, 2}) {
    for (const int patch : {3, 5}) {
      DbfParams p;
      p.subcells = subcells;
      p.patch_cells = patch;
      DiscreteBayesFilter f(map, p);
      f.measure(random_obs(30, ObsKind::kBinary, rng));
      EXPECT_NEAR(f.last_log_evidence(), f.last_log_uniform_evidence(), 1e-9) << subcells << " " << patch;
      f.measure(random_obs(30, ObsKind::kBinary, rng));  // the belief is not uniform any more
      double total = 0.0;
      std::size_t states = 0;
      for (int l = 0; l < f.layers(); ++l) {
        const auto lik = f.fine_likelihood(l);
        for (int r = 0; r < map.rows() * subcells; ++r)
          for (int c = 0; c < map.cols() * subcells; ++c) {
            if (!map.is_free({r / subcells, c / subcells})) continue;
            total += lik[static_cast<std::size_t>(r) * map.cols() * subcells + c];
            ++states;
          }
      }
      EXPECT_NEAR(f.last_log_uniform_evidence(), std::log(total / static_cast<double>(states)), 1e-9) << subcells << " " << patch;
      EXPECT_NE(f.last_log_evidence(), f.last_log_uniform_evidence());
    }
  }
}

// What no sensor saw is neither free nor occupied. A robot facing east sees the wall to its
// north-west-ahead (the top middle block), an obstacle ahead-right the map does not have (the
// bottom-right block), and nothing behind it (the left third, unknown). At (2, 2) and (2, 6) the
// seen part fits alike: five blocks of the six seen match, and the MSE is over the seen pixels.
// What lies behind the two differs ((3, 5) is wall): drawn free, the unseen third tells them
// apart by what was not seen.
TEST(DiscreteBayesFilterUnknown, UnseenPixelsCountNeitherFreeNorOccupied) {
  const CoarseMap map = from_rows({
      "#########",
      "###.###.#",
      "#.......#",
      "#....#..#",
      "#########",
  });
  LocalOccupancy obs(LocalOccupancyParams{96, 0.01});
  for (int r = 0; r < 96; ++r)
    for (int c = 0; c < 96; ++c) {
      const bool occupied = (r < 32 && c >= 32 && c < 64) || (r >= 64 && c >= 64);
      obs.set(r, c, c < 32 ? kOccupancyUnknown : (occupied ? 0.0f : 1.0f));
    }
  DbfParams p;
  p.gamma = 1.0;
  p.occupied_saturation = 1.0;
  DiscreteBayesFilter f(map, p);
  f.measure(obs);
  const double seen = 96.0 * 64.0, block = 32.0 * 32.0;
  EXPECT_NEAR(f.likelihood(0)[map.index({2, 2})], 1.0 - block / seen, 1e-12);
  EXPECT_NEAR(f.likelihood(0)[map.index({2, 6})], 1.0 - block / seen, 1e-12);
  LocalOccupancy as_free = obs;
  for (float& v : as_free.data()) v = v == kOccupancyUnknown ? 1.0f : v;
  DiscreteBayesFilter g(map, p);
  g.measure(as_free);
  EXPECT_NE(g.likelihood(0)[map.index({2, 6})], g.likelihood(0)[map.index({2, 2})]);

  // A grid with nothing seen scores every state 1 and leaves the belief as it was.
  DiscreteBayesFilter h(map, p);
  const std::vector<double> before = flatten(h);
  h.measure(LocalOccupancy(LocalOccupancyParams{96, 0.01}, kOccupancyUnknown));
  const std::vector<double> after = flatten(h);
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_NEAR(after[i], before[i], 1e-15);
  for (const double v : h.likelihood(0)) EXPECT_EQ(v, 1.0);
  DbfParams fine = p;
  fine.subcells = 2;
  DiscreteBayesFilter hs(map, fine);
  const std::vector<double> before_fine = flatten(hs);
  hs.measure(LocalOccupancy(LocalOccupancyParams{96, 0.01}, kOccupancyUnknown));
  const std::vector<double> after_fine = flatten(hs);
  for (std::size_t i = 0; i < before_fine.size(); ++i) ASSERT_NEAR(after_fine[i], before_fine[i], 1e-15);
}

TEST(DiscreteBayesFilterSaturation, PartlyOccupiedBlockMatchesAnOccupiedCell) {
  const CoarseMap map = from_rows({
      ".....",
      "..#..",  // cell (2, 2) has an occupied neighbour to its north
      ".....",
      ".....",
      ".....",
      ".....",
  });
  LocalOccupancy obs(LocalOccupancyParams{96, 0.01});
  // Robot facing east: its left (north on the map for layer E) is rows 0..31; the wall seen in
  // the middle column block fills the outer quarter of it (rows 0..7).
  for (int r = 0; r < 8; ++r)
    for (int c = 32; c < 64; ++c) obs.set(r, c, 0.0f);
  DbfParams sat;
  sat.gamma = 1.0;
  sat.occupied_saturation = 0.25;
  DiscreteBayesFilter f(map, sat);
  f.measure(obs);
  const std::size_t cell = map.index({2, 2});
  EXPECT_NEAR(f.likelihood(0)[cell], 1.0, 1e-12);  // every block matched
  DbfParams plain = sat;
  plain.occupied_saturation = 1.0;
  DiscreteBayesFilter g(map, plain);
  g.measure(obs);
  // Plain MSE: the occupied block's 24 free rows x 32 cols disagree.
  EXPECT_NEAR(g.likelihood(0)[cell], 1.0 - 24.0 * 32.0 / (96.0 * 96.0), 1e-12);
  // And the open cell (4, 2), whose patch has no wall, is now the worse match, not the better.
  const std::size_t open = map.index({4, 2});
  EXPECT_GT(f.likelihood(0)[cell], f.likelihood(0)[open]);
  EXPECT_LT(g.likelihood(0)[cell], g.likelihood(0)[open]);
}

TEST_P(DiscreteBayesFilterMeasure, KnownHeadingUsesThatHeadingsRotation) {
  const MeasureCase mc = GetParam();
  std::mt19937 rng(static_cast<unsigned>(7 * mc.n));
  const CoarseMap map = random_map(6, 5, rng);
  const LocalOccupancy obs = random_obs(mc.n, mc.kind, rng);
  DbfParams params;
  params.gamma = mc.gamma;
  params.binarize = mc.binarize;
  params.known_heading = true;
  for (const Heading h : kHeadings) {
    DiscreteBayesFilter f(map, params, h);
    f.measure(obs);
    const std::vector<double> expected = naive_likelihood(map, obs, params, h);
    for (std::size_t i = 0; i < expected.size(); ++i) {
      ASSERT_NEAR(f.likelihood(0)[i], expected[i], 1e-9) << heading_name(h) << " cell " << i;
    }
  }
}

std::vector<MeasureCase> measure_cases() {
  std::vector<MeasureCase> out;
  // 3 px is below what LocalOccupancy accepts (8); 8..11 cover every side mod 3 at small sizes.
  for (const int n : {128, 64, 127, 8, 9, 10, 11})
    for (const double gamma : {1.0, 2.0, 4.0}) {
      out.push_back({n, gamma, ObsKind::kSoft, false});
      out.push_back({n, gamma, ObsKind::kSoft, true});
      out.push_back({n, gamma, ObsKind::kBinary, true});
      out.push_back({n, gamma, ObsKind::kPartial, true});
      out.push_back({n, gamma, ObsKind::kPartial, false});
    }
  return out;
}

std::string measure_case_name(const ::testing::TestParamInfo<MeasureCase>& info) {
  const MeasureCase& mc = info.param;
  return "N" + std::to_string(mc.n) + "_gamma" + std::to_string(static_cast<int>(mc.gamma)) +
         obs_kind_name(mc.kind) + (mc.binarize ? "_binarized" : "");
}

INSTANTIATE_TEST_SUITE_P(DiscreteBayesFilterSizes, DiscreteBayesFilterMeasure,
                         ::testing::ValuesIn(measure_cases()), measure_case_name);

TEST(DiscreteBayesFilterReference, QuarterTurnCounterClockwiseSendsForwardUp) {
  // The naive reference must itself follow the header: the robot's forward (O's right edge)
  // points up (map north) for N, left for W, down for S.
  testing::NaiveImage img(9);
  img.at(4, 8) = 1.0;  // straight ahead of the robot
  EXPECT_EQ(testing::naive_rotate_to(img, Heading::kEast).at(4, 8), 1.0);
  EXPECT_EQ(testing::naive_rotate_to(img, Heading::kNorth).at(0, 4), 1.0);
  EXPECT_EQ(testing::naive_rotate_to(img, Heading::kWest).at(4, 0), 1.0);
  EXPECT_EQ(testing::naive_rotate_to(img, Heading::kSouth).at(8, 4), 1.0);
}

// A robot with a wall on its left. On a map whose only inner wall runs east-west, that matches a
// robot just south of the wall facing east, or just north of it facing west; the map edge (off the
// map is occupied) plays the wall for a robot facing north along the west edge, or south along
// the east edge. Swapping E and W (thesis study §7 item 5) would score the wrong side perfectly.
TEST(DiscreteBayesFilterRotation, WallOnTheLeftMatchesTheCellsWithTheWallOnTheLeft) {
  const CoarseMap map = from_rows({
      ".........",
      ".........",
      ".........",
      ".........",
      "..#####..",
      ".........",
      ".........",
      ".........",
      ".........",
  });
  LocalOccupancy obs(LocalOccupancyParams{96, 0.01});
  for (int r = 0; r < 32; ++r)  // row block 0 is the robot's left (+row is its right)
    for (int c = 0; c < 96; ++c) obs.set(r, c, 0.0f);
  DbfParams params;
  params.gamma = 1.0;
  DiscreteBayesFilter f(map, params);
  f.measure(obs);

  const auto lik = [&](Heading h, int r, int c) {
    return f.likelihood(static_cast<int>(h))[map.index({r, c})];
  };
  EXPECT_DOUBLE_EQ(lik(Heading::kEast, 5, 4), 1.0);  // wall to the north
  EXPECT_DOUBLE_EQ(lik(Heading::kWest, 3, 4), 1.0);  // wall to the south
  EXPECT_DOUBLE_EQ(lik(Heading::kNorth, 2, 0), 1.0);  // map edge to the west
  EXPECT_DOUBLE_EQ(lik(Heading::kSouth, 2, 8), 1.0);  // map edge to the east
  EXPECT_LT(lik(Heading::kEast, 3, 4), 0.5);  // wall on the right instead: 6 of 9 blocks wrong
  EXPECT_LT(lik(Heading::kWest, 5, 4), 0.5);
  EXPECT_LT(lik(Heading::kNorth, 2, 8), 0.5);
  EXPECT_LT(lik(Heading::kSouth, 2, 0), 0.5);
  // Open floor: the wall is missing, 3 of 9 blocks wrong.
  EXPECT_NEAR(lik(Heading::kEast, 7, 4), 2.0 / 3.0, 0.01);
}

// --- Prediction --------------------------------------------------------------------------------

DbfParams known(bool k = true) {
  DbfParams p;
  p.known_heading = k;
  return p;
}

void expect_layer(const DiscreteBayesFilter& f, int layer, const std::vector<double>& expected) {
  const auto b = f.belief(layer);
  ASSERT_EQ(b.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(b[i], expected[i], 1e-12) << "layer " << layer << " cell " << i;
  }
}

TEST(DiscreteBayesFilterPredict, MassMovesAlongTheHeadingAndStaysWhenBlocked) {
  DiscreteBayesFilter f(from_rows({"....."}), known(), Heading::kEast);
  f.predict_forward(1.0);
  expect_layer(f, 0, {0.0, 0.2, 0.2, 0.2, 0.4});  // the last cell is blocked by the map edge
  f.predict_forward(0.0);
  expect_layer(f, 0, {0.0, 0.2, 0.2, 0.2, 0.4});
  f.reset_uniform();
  f.predict_forward(0.5);
  expect_layer(f, 0, {0.1, 0.2, 0.2, 0.2, 0.3});
}

TEST(DiscreteBayesFilterPredict, OccupiedCellsHoldNothingAndBlockTheMove) {
  DiscreteBayesFilter f(from_rows({"..#.?"}), known(), Heading::kEast);
  expect_layer(f, 0, {1.0 / 3, 1.0 / 3, 0.0, 1.0 / 3, 0.0});  // unknown counts as occupied
  f.predict_forward(1.0);
  expect_layer(f, 0, {0.0, 2.0 / 3, 0.0, 1.0 / 3, 0.0});
}

TEST(DiscreteBayesFilterPredict, KnownHeadingMovesAlongThatHeading) {
  DiscreteBayesFilter f(from_rows({".", ".", "#", ".", "."}), known(), Heading::kNorth);
  f.predict_forward(1.0);
  expect_layer(f, 0, {0.5, 0.0, 0.0, 0.5, 0.0});
}

TEST(DiscreteBayesFilterPredict, EachLayerMovesAlongItsOwnHeading) {
  DiscreteBayesFilter f(from_rows({"....."}), DbfParams{});
  f.predict_forward(1.0);
  expect_layer(f, 0, {0.0, 0.05, 0.05, 0.05, 0.1});  // E
  expect_layer(f, 1, {0.05, 0.05, 0.05, 0.05, 0.05});  // N: the map edge blocks every cell
  expect_layer(f, 2, {0.1, 0.05, 0.05, 0.05, 0.0});  // W
  expect_layer(f, 3, {0.05, 0.05, 0.05, 0.05, 0.05});  // S
}

TEST(DiscreteBayesFilterPredict, EqualsNaiveOnRandomMapsAndBeliefs) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 5; ++trial) {
    const CoarseMap map = random_map(8, 11, rng);
    DiscreteBayesFilter f(map, DbfParams{});
    f.measure(random_obs(16, ObsKind::kSoft, rng));
    testing::NaiveBelief naive{{kHeadings.begin(), kHeadings.end()}, {}};
    for (int l = 0; l < 4; ++l) {
      const auto b = f.belief(l);
      naive.layers.emplace_back(b.begin(), b.end());
    }
    const double p_move = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    f.predict_forward(p_move);
    testing::naive_predict_forward(map, p_move, naive);
    for (int l = 0; l < 4; ++l) expect_layer(f, l, naive.layers[static_cast<std::size_t>(l)]);
  }
}

TEST(DiscreteBayesFilterPredict, RejectsAMoveProbabilityOutsideZeroToOne) {
  DiscreteBayesFilter f(from_rows({"..."}), DbfParams{});
  const std::vector<double> before = flatten(f);
  EXPECT_THROW(f.predict_forward(-0.01), std::invalid_argument);
  EXPECT_THROW(f.predict_forward(1.01), std::invalid_argument);
  EXPECT_THROW(f.predict_forward(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_EQ(flatten(f), before);
}

// A 4-layer belief whose layers all differ: E and W after a forward move along a corridor.
DiscreteBayesFilter corridor_after_move() {
  DiscreteBayesFilter f(from_rows({"....."}), DbfParams{});
  f.predict_forward(1.0);
  return f;
}

TEST(DiscreteBayesFilterTurn, LeftAndRightRotateTheLayers) {
  const DiscreteBayesFilter before = corridor_after_move();
  DiscreteBayesFilter left = before;
  left.predict_turn(Turn::kLeft);
  DiscreteBayesFilter right = before;
  right.predict_turn(Turn::kRight);
  for (int l = 0; l < 4; ++l) {
    const Heading h = before.layer_heading(l);
    const auto from = before.belief(l);
    const auto to_left = left.belief(static_cast<int>(turned_left(h)));
    const auto to_right = right.belief(static_cast<int>(turned_right(h)));
    EXPECT_TRUE(std::equal(from.begin(), from.end(), to_left.begin())) << heading_name(h);
    EXPECT_TRUE(std::equal(from.begin(), from.end(), to_right.begin())) << heading_name(h);
  }
  // Concretely: the east-moved mass now faces north after a left turn, south after a right one.
  expect_layer(left, 1, {0.0, 0.05, 0.05, 0.05, 0.1});
  expect_layer(right, 3, {0.0, 0.05, 0.05, 0.05, 0.1});
}

TEST(DiscreteBayesFilterTurn, FourLeftsAndLeftRightAreIdentities) {
  const DiscreteBayesFilter before = corridor_after_move();
  DiscreteBayesFilter f = before;
  for (int k = 0; k < 4; ++k) f.predict_turn(Turn::kLeft);
  EXPECT_EQ(flatten(f), flatten(before));
  f.predict_turn(Turn::kLeft);
  EXPECT_NE(flatten(f), flatten(before));
  f.predict_turn(Turn::kRight);
  EXPECT_EQ(flatten(f), flatten(before));
}

TEST(DiscreteBayesFilterTurn, KnownHeadingTurnLeavesTheBelief) {
  DiscreteBayesFilter f(from_rows({"....."}), known(), Heading::kEast);
  f.predict_forward(1.0);
  const std::vector<double> before = flatten(f);
  f.predict_turn(Turn::kLeft);
  f.predict_turn(Turn::kRight);
  f.predict_turn(Turn::kRight);
  EXPECT_EQ(flatten(f), before);
  EXPECT_EQ(f.layer_heading(0), Heading::kEast);
}

// --- Closed loop -------------------------------------------------------------------------------

// A robot that sees its true neighbourhood exactly: forward if it can, else turn left. The map has
// no symmetry, so the true (cell, heading) must soon become the unique argmax and stay so, with
// its probability climbing (slowly: with gamma 2 one wrong block of nine costs only 21%).
TEST(DiscreteBayesFilterLoop, PerfectObservationsLocalizeCellAndHeading) {
  const CoarseMap map = from_rows({
      "##########",
      "#....#...#",
      "#.##...#.#",
      "#..#.###.#",
      "##.....#.#",
      "#..#.#...#",
      "#.##.#.###",
      "#....#...#",
      "##########",
  });
  for (const double p_move : {1.0, 0.8}) {
    SCOPED_TRACE("p_move " + std::to_string(p_move));
    // Perfect views have whole blocks occupied or free: plain MSE is their exact model (the
    // saturated one is for LiDAR views, which see only a wall's near side).
    DbfParams params;
    params.occupied_saturation = 1.0;
    DiscreteBayesFilter f(map, params);
    CellIndex cell{7, 1};  // a corner that five other (cell, heading) states look exactly like
    Heading heading = Heading::kEast;
    int first_unique = -1;
    std::array<Hypothesis, 2> top{};
    for (int t = 0; t < 30; ++t) {
      f.measure(naive_robot_view(map, cell, heading, 32));
      ASSERT_EQ(f.top_k(top), 2u);
      const bool unique_truth =
          top[0].cell == cell && top[0].heading == heading && top[0].p > top[1].p;
      if (unique_truth && first_unique < 0) first_unique = t;
      if (first_unique >= 0) {
        EXPECT_TRUE(unique_truth) << "lost at step " << t;
      }
      if (t == 0) {
        EXPECT_EQ(top[0].p, top[1].p) << "one look should not be enough";
      }
      if (t == 10) {
        EXPECT_GT(top[0].p, 0.5);
      }
      if (map.is_free(step(cell, heading))) {
        cell = step(cell, heading);
        f.predict_forward(p_move);
      } else {
        heading = turned_left(heading);
        f.predict_turn(Turn::kLeft);
      }
    }
    EXPECT_GE(first_unique, 1);
    EXPECT_LE(first_unique, 4);
    EXPECT_GT(f.best().p, 0.9);
  }
}

// --- Queries -----------------------------------------------------------------------------------

TEST(DiscreteBayesFilterQuery, TiesGoToTheLowestLayerRowCol) {
  DiscreteBayesFilter f(from_rows({"#..", "..."}), DbfParams{});
  const Hypothesis b = f.best();
  EXPECT_EQ(b.heading, Heading::kEast);
  EXPECT_EQ(b.cell, (CellIndex{0, 1}));
  EXPECT_DOUBLE_EQ(b.p, 1.0 / 20);
  // A move piles 2/20 against walls in every layer; the first pile in (layer, row, col) order,
  // E at (0, 2), wins over E (1, 2), W (0, 1), N (0, 1) and the rest.
  f.predict_forward(1.0);
  const Hypothesis w = f.best();
  EXPECT_EQ(w.heading, Heading::kEast);
  EXPECT_EQ(w.cell, (CellIndex{0, 2}));
  EXPECT_DOUBLE_EQ(w.p, 2.0 / 20);
}

TEST(DiscreteBayesFilterQuery, TopKIsSortedByProbabilityThenLayerRowCol) {
  std::mt19937 rng(5);
  const CoarseMap map = random_map(6, 7, rng);
  DiscreteBayesFilter f(map, DbfParams{});
  f.measure(random_obs(24, ObsKind::kBinary, rng));
  f.predict_forward(1.0);  // leaves exact ties among moved cells

  std::vector<Hypothesis> all;
  for (int l = 0; l < 4; ++l)
    for (int r = 0; r < map.rows(); ++r)
      for (int c = 0; c < map.cols(); ++c)
        if (map.is_free({r, c})) {
          all.push_back({f.layer_heading(l), {r, c}, f.belief(l)[map.index({r, c})]});
        }
  std::stable_sort(all.begin(), all.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.p > b.p; });

  std::vector<Hypothesis> top(7);
  ASSERT_EQ(f.top_k(top), 7u);
  for (std::size_t i = 0; i < top.size(); ++i) {
    EXPECT_EQ(top[i].heading, all[i].heading) << i;
    EXPECT_EQ(top[i].cell, all[i].cell) << i;
    EXPECT_EQ(top[i].p, all[i].p) << i;
  }
  EXPECT_EQ(top[0].cell, f.best().cell);

  std::vector<Hypothesis> every(all.size() + 5);
  ASSERT_EQ(f.top_k(every), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(every[i].cell, all[i].cell) << i;
    EXPECT_EQ(every[i].heading, all[i].heading) << i;
  }
  EXPECT_EQ(f.top_k(std::span<Hypothesis>{}), 0u);
}

TEST(DiscreteBayesFilterQuery, EntropyOfUniformIsLogOfStates) {
  const CoarseMap map = from_rows({"#...", "..?.", "...."});
  DiscreteBayesFilter four(map, DbfParams{});
  EXPECT_NEAR(four.entropy(), std::log(4.0 * 10), 1e-12);
  DiscreteBayesFilter one(map, known(), Heading::kSouth);
  EXPECT_NEAR(one.entropy(), std::log(10.0), 1e-12);

  std::mt19937 rng(3);
  four.measure(random_obs(12, ObsKind::kBinary, rng));
  double h = 0.0;
  for (int l = 0; l < 4; ++l)
    for (const double p : four.belief(l))
      if (p > 0) h -= p * std::log(p);
  EXPECT_NEAR(four.entropy(), h, 1e-12);
  EXPECT_LT(four.entropy(), std::log(40.0));
}

TEST(DiscreteBayesFilterQuery, MassOfSumsTheLayers) {
  DiscreteBayesFilter f(from_rows({"....."}), DbfParams{});
  f.predict_forward(1.0);
  EXPECT_NEAR(f.mass_of({0, 0}), 0.0 + 0.05 + 0.1 + 0.05, 1e-12);
  EXPECT_NEAR(f.mass_of({0, 2}), 0.2, 1e-12);
  EXPECT_EQ(f.mass_of({1, 0}), 0.0);
  EXPECT_EQ(f.mass_of({0, -1}), 0.0);
  double total = 0.0;
  for (int c = 0; c < 5; ++c) total += f.mass_of({0, c});
  EXPECT_NEAR(total, 1.0, 1e-12);
}

TEST(DiscreteBayesFilterQuery, MixUniformBlendsTowardsUniform) {
  DiscreteBayesFilter f(from_rows({"..#.."}), known(), Heading::kEast);
  f.predict_forward(1.0);  // {0, .5, 0, 0, .5}
  DiscreteBayesFilter none = f;
  none.mix_uniform(0.0);
  expect_layer(none, 0, {0.0, 0.5, 0.0, 0.0, 0.5});
  DiscreteBayesFilter half = f;
  half.mix_uniform(0.5);
  expect_layer(half, 0, {0.125, 0.375, 0.0, 0.125, 0.375});
  f.mix_uniform(1.0);
  expect_layer(f, 0, {0.25, 0.25, 0.0, 0.25, 0.25});
  EXPECT_THROW(f.mix_uniform(-0.1), std::invalid_argument);
  EXPECT_THROW(f.mix_uniform(1.5), std::invalid_argument);
  EXPECT_THROW(f.mix_uniform(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

TEST(DiscreteBayesFilterQuery, KnownHeadingModeHasOneLayer) {
  DiscreteBayesFilter f(from_rows({"...", "..."}), known(), Heading::kWest);
  EXPECT_EQ(f.layers(), 1);
  EXPECT_EQ(f.rows(), 2);
  EXPECT_EQ(f.cols(), 3);
  EXPECT_EQ(f.layer_heading(0), Heading::kWest);
  EXPECT_EQ(f.best().heading, Heading::kWest);
  EXPECT_THROW(f.belief(1), std::out_of_range);
  EXPECT_THROW(f.likelihood(-1), std::out_of_range);
  EXPECT_THROW(f.layer_heading(1), std::out_of_range);
  DiscreteBayesFilter four(from_rows({"..."}), DbfParams{});
  EXPECT_EQ(four.layers(), 4);
  EXPECT_THROW(four.belief(4), std::out_of_range);
}

TEST(DiscreteBayesFilterQuery, LikelihoodIsOneBeforeTheFirstMeasurement) {
  DiscreteBayesFilter f(from_rows({"#.."}), DbfParams{});
  for (int l = 0; l < 4; ++l) EXPECT_EQ(sum(f.likelihood(l)), 3.0);
}

// --- Numerics and bad input --------------------------------------------------------------------

TEST(DiscreteBayesFilterNumerics, AnUnderflowedBeliefResetsToUniform) {
  // Every likelihood sits at a subnormal floor, so the whole belief underflows in one step.
  DbfParams params;
  params.gamma = 1e6;
  params.likelihood_floor = 1e-310;
  DiscreteBayesFilter f(from_rows({"...", "...", "..."}), params);
  f.measure(LocalOccupancy(LocalOccupancyParams{9, 0.01}, 0.0f));  // all occupied: no match
  EXPECT_NEAR(f.entropy(), std::log(36.0), 1e-12);
  EXPECT_DOUBLE_EQ(f.belief(2)[4], 1.0 / 36);
}

TEST(DiscreteBayesFilterNumerics, BeliefStaysNormalisedAndFiniteOverALongRun) {
  std::mt19937 rng(9);
  const CoarseMap map = random_map(12, 12, rng);
  DiscreteBayesFilter f(map, DbfParams{});
  const LocalOccupancy obs = random_obs(16, ObsKind::kBinary, rng);
  for (int t = 0; t < 500; ++t) {
    f.measure(obs);
    f.predict_forward(0.7);
    if (t % 7 == 0) f.predict_turn(Turn::kLeft);
  }
  double total = 0.0;
  for (int l = 0; l < 4; ++l)
    for (const double p : f.belief(l)) {
      ASSERT_TRUE(p == 0.0 || p >= std::numeric_limits<double>::min());  // no subnormals
      total += p;
    }
  EXPECT_NEAR(total, 1.0, 1e-9);
}

TEST(DiscreteBayesFilterBadInput, RejectsBadParams) {
  const CoarseMap map = from_rows({"..."});
  const auto with = [](double gamma, double floor) {
    DbfParams p;
    p.gamma = gamma;
    p.likelihood_floor = floor;
    return p;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(DiscreteBayesFilter(map, with(0.0, 1e-6)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(-1.0, 1e-6)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(nan, 1e-6)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(inf, 1e-6)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(2.0, 0.0)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(2.0, 1.0)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, with(2.0, nan)), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(map, known(), static_cast<Heading>(4)), std::invalid_argument);
  EXPECT_NO_THROW(DiscreteBayesFilter(map, with(0.5, 0.999)));
  for (const int bad : {0, 1, 2, 4, 9}) {
    DbfParams p;
    p.patch_cells = bad;
    EXPECT_THROW(DiscreteBayesFilter(map, p), std::invalid_argument) << bad;
  }
  for (const double bad : {0.0, -0.1, 1.5, nan}) {
    DbfParams p;
    p.occupied_saturation = bad;
    EXPECT_THROW(DiscreteBayesFilter(map, p), std::invalid_argument) << bad;
  }
}

TEST(DiscreteBayesFilterBadInput, RejectsAMapWithNoFreeCell) {
  EXPECT_THROW(DiscreteBayesFilter(from_rows({"##", "?#"}), DbfParams{}), std::invalid_argument);
  EXPECT_THROW(DiscreteBayesFilter(CoarseMap{}, DbfParams{}), std::invalid_argument);
}

TEST(DiscreteBayesFilterBadInput, RejectsMalformedOrNonFiniteObservationsUntouched) {
  DiscreteBayesFilter f(from_rows({"...", ".#."}), DbfParams{});
  f.predict_forward(1.0);
  const std::vector<double> before = flatten(f);

  LocalOccupancy short_data(LocalOccupancyParams{8, 0.01});
  short_data.data().resize(2 * 2);  // side 8 claimed, 2x2 held
  EXPECT_THROW(f.measure(short_data), std::invalid_argument);

  LocalOccupancy nan_pixel(LocalOccupancyParams{8, 0.01});
  nan_pixel.set(3, 5, std::numeric_limits<float>::quiet_NaN());
  EXPECT_THROW(f.measure(nan_pixel), std::invalid_argument);
  LocalOccupancy inf_pixel(LocalOccupancyParams{8, 0.01});
  inf_pixel.set(7, 7, std::numeric_limits<float>::infinity());
  EXPECT_THROW(f.measure(inf_pixel), std::invalid_argument);
  EXPECT_EQ(flatten(f), before);

  // Out-of-range values are clamped, so they score like 0 and 1.
  LocalOccupancy wild(LocalOccupancyParams{8, 0.01});
  LocalOccupancy tame(LocalOccupancyParams{8, 0.01});
  for (int c = 0; c < 8; ++c) {
    wild.set(0, c, -3.0f);
    tame.set(0, c, 0.0f);
    wild.set(7, c, 5.0f);
  }
  DbfParams soft;
  soft.binarize = false;
  DiscreteBayesFilter a(from_rows({"...", ".#."}), soft);
  DiscreteBayesFilter b = a;
  a.measure(wild);
  b.measure(tame);
  EXPECT_EQ(flatten(a), flatten(b));
}

// --- Sub-cells ---------------------------------------------------------------------------------

struct SubcellCase {
  int n;
  int subcells;
  int patch;
  ObsKind kind;
  bool binarize;
};

class DiscreteBayesFilterSubcells : public ::testing::TestWithParam<SubcellCase> {};

TEST_P(DiscreteBayesFilterSubcells, FineLikelihoodEqualsNaiveAndTheCellViewsAreItsMarginals) {
  const SubcellCase sc = GetParam();
  std::mt19937 rng(static_cast<unsigned>(97 * sc.n + 7 * sc.subcells + sc.patch));
  const CoarseMap map = random_map(6, 7, rng);
  const LocalOccupancy obs = random_obs(sc.n, sc.kind, rng);
  for (const double saturation : {1.0, 0.1}) {
    SCOPED_TRACE("occupied_saturation " + std::to_string(saturation));
    DbfParams params;
    params.gamma = 3.0;
    params.binarize = sc.binarize;
    params.likelihood_floor = 1e-9;
    params.occupied_saturation = saturation;
    params.patch_cells = sc.patch;
    params.subcells = sc.subcells;
    DiscreteBayesFilter f(map, params);
    f.measure(obs);
    const int s = sc.subcells, fcols = map.cols() * s;
    double fine_total = 0.0;
    std::vector<std::vector<double>> expected(4);
    for (int l = 0; l < 4; ++l) {
      expected[static_cast<std::size_t>(l)] = testing::naive_fine_likelihood(map, obs, params, f.layer_heading(l));
      const auto got = f.fine_likelihood(l);
      ASSERT_EQ(got.size(), expected[static_cast<std::size_t>(l)].size());
      for (std::size_t i = 0; i < got.size(); ++i) {
        // Occupied cells' states are not scored with sub-cells (the header says so): 0.
        const CellIndex at{static_cast<int>(i) / fcols / s, static_cast<int>(i) % fcols / s};
        if (!map.is_free(at)) expected[static_cast<std::size_t>(l)][i] = 0.0;
        ASSERT_NEAR(got[i], expected[static_cast<std::size_t>(l)][i], 1e-9) << "layer " << l << " state " << i;
      }
      // Uniform prior over free states: the posterior is the likelihood on free states.
      for (std::size_t i = 0; i < got.size(); ++i) {
        const CellIndex cell{static_cast<int>(i) / fcols / s, static_cast<int>(i) % fcols / s};
        if (map.is_free(cell)) fine_total += got[i];
      }
    }
    for (int l = 0; l < 4; ++l) {
      const auto fine = f.fine_belief(l);
      const auto coarse = f.belief(l);
      const auto coarse_lik = f.likelihood(l);
      const std::vector<double>& lik = expected[static_cast<std::size_t>(l)];
      for (int r = 0; r < map.rows(); ++r)
        for (int c = 0; c < map.cols(); ++c) {
          double mass = 0.0, best = 0.0, naive_mass = 0.0;
          for (int q = 0; q < s * s; ++q) {
            const std::size_t i = static_cast<std::size_t>((r * s + q / s) * fcols + c * s + q % s);
            mass += fine[i];
            best = std::max(best, lik[i]);
            naive_mass += map.is_free({r, c}) ? lik[i] / fine_total : 0.0;
          }
          const std::size_t ci = map.index({r, c});
          ASSERT_NEAR(coarse[ci], mass, 1e-12);
          ASSERT_NEAR(coarse[ci], naive_mass, 1e-9);
          ASSERT_NEAR(coarse_lik[ci], best, 1e-9);
        }
    }
  }
}

std::vector<SubcellCase> subcell_cases() {
  std::vector<SubcellCase> out;
  for (const int n : {16, 33})
    for (const int s : {2, 3, 4})
      for (const int k : {3, 5}) {
        out.push_back({n, s, k, ObsKind::kSoft, false});
        out.push_back({n, s, k, ObsKind::kBinary, true});
        out.push_back({n, s, k, ObsKind::kPartial, true});
      }
  out.push_back({128, 3, 5, ObsKind::kBinary, true});
  out.push_back({128, 3, 5, ObsKind::kPartial, true});
  return out;
}

std::string subcell_case_name(const ::testing::TestParamInfo<SubcellCase>& info) {
  const SubcellCase& c = info.param;
  return "N" + std::to_string(c.n) + "_s" + std::to_string(c.subcells) + "_k" + std::to_string(c.patch) +
         obs_kind_name(c.kind);
}

INSTANTIATE_TEST_SUITE_P(DiscreteBayesFilterSubcellSizes, DiscreteBayesFilterSubcells,
                         ::testing::ValuesIn(subcell_cases()), subcell_case_name);

TEST(DiscreteBayesFilterSubcells, ARobotNearAWallIsPlacedInTheSubcellNextToIt) {
  // A corridor's north wall seen 23 px = 1.15 cells away: the robot stands in the northern third
  // of the cell two below the wall. With one state per cell nothing could say so. (Plain MSE: the
  // saturated error accepts a wall anywhere inside its occupied cell, so it could not tell either.)
  const CoarseMap map = from_rows({"#######", ".......", ".......", ".......", "#######"});
  const int n = 60, k = 3;
  LocalOccupancy obs(LocalOccupancyParams{n, 0.01});
  // Robot facing east, 20 px per cell: the wall and everything beyond it are rows 0..6 of O.
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) obs.set(r, c, r < 30 - 23 ? 0.0f : 1.0f);
  DbfParams params;
  params.patch_cells = k;
  params.subcells = 3;
  params.occupied_saturation = 1.0;
  params.known_heading = true;
  DiscreteBayesFilter f(map, params, Heading::kEast);
  f.measure(obs);
  const auto fine = f.fine_belief(0);
  const int fcols = map.cols() * 3;
  const auto best = static_cast<int>(std::max_element(fine.begin(), fine.end()) - fine.begin());
  EXPECT_EQ(best / fcols, 3 * 2 + 0) << "row 2 of the map, its northern sub-cell";
}

TEST(DiscreteBayesFilterTravel, MoveDistributionMatchesTheNaiveIntegral) {
  // A long open corridor: no mass stops at a wall, so each state's mass spreads exactly as the
  // move distribution says.
  const CoarseMap map = from_rows({std::string(12, '.')});
  for (const int s : {1, 3})
    for (const auto& [cells, sigma] : std::vector<std::pair<double, double>>{{1.0, 0.0}, {0.7, 0.0}, {1.3, 0.05}, {2.0, 0.2}}) {
      SCOPED_TRACE("s " + std::to_string(s) + ", cells " + std::to_string(cells) + ", sigma " + std::to_string(sigma));
      DbfParams params;
      params.subcells = s;
      params.known_heading = true;
      DiscreteBayesFilter f(map, params, Heading::kEast);
      std::vector<double> start(static_cast<std::size_t>(12 * s * s), 0.0);
      // One unit of mass in the first state of cell 0 is not reachable through the API, so compare
      // the uniform start's spread against the naive transition on the same states.
      const auto u = f.fine_belief(0);
      start.assign(u.begin(), u.end());
      f.predict_travel(cells, sigma);
      const std::vector<double> p = testing::naive_move_distribution(cells * s, sigma * cells * s, 12 * s);
      std::vector<double> expected = testing::naive_predict_travel(map, s, Heading::kEast, p, start);
      const auto got = f.fine_belief(0);
      for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], expected[i], 2e-4) << "state " << i;
    }
}

TEST(DiscreteBayesFilterTravel, EqualsNaiveOnRandomMapsWithWalls) {
  std::mt19937 rng(5);
  for (const int s : {1, 2, 3}) {
    const CoarseMap map = random_map(7, 8, rng);
    DbfParams params;
    params.subcells = s;
    DiscreteBayesFilter f(map, params);
    f.measure(random_obs(24, ObsKind::kSoft, rng));
    std::vector<std::vector<double>> before;
    for (int l = 0; l < 4; ++l) before.emplace_back(f.fine_belief(l).begin(), f.fine_belief(l).end());
    f.predict_travel(1.4, 0.0);  // exact: no quadrature
    const std::vector<double> p = testing::naive_move_distribution(1.4 * s, 0.0, 20 * s);
    std::vector<std::vector<double>> expected;
    double total = 0.0;
    for (int l = 0; l < 4; ++l) {
      expected.push_back(testing::naive_predict_travel(map, s, f.layer_heading(l), p, before[static_cast<std::size_t>(l)]));
      for (const double v : expected.back()) total += v;
    }
    for (int l = 0; l < 4; ++l) {
      const auto got = f.fine_belief(l);
      for (std::size_t i = 0; i < got.size(); ++i)
        EXPECT_NEAR(got[i], expected[static_cast<std::size_t>(l)][i] / total, 1e-3 / static_cast<double>(got.size()))
            << "s " << s << " layer " << l << " state " << i;
    }
  }
}

TEST(DiscreteBayesFilterTravel, OneCellOrLessEqualsTheThesisSplit) {
  std::mt19937 rng(8);
  const CoarseMap map = random_map(6, 9, rng);
  for (const double p : {0.0, 0.35, 1.0}) {
    DiscreteBayesFilter a(map, DbfParams{});
    a.measure(random_obs(16, ObsKind::kSoft, rng));
    DiscreteBayesFilter b = a;
    a.predict_forward(p);
    b.predict_travel(p, 0.0);
    const std::vector<double> fa = flatten(a), fb = flatten(b);
    for (std::size_t i = 0; i < fa.size(); ++i) ASSERT_NEAR(fa[i], fb[i], 1e-12) << "p " << p;
  }
}

TEST(DiscreteBayesFilterTravel, RejectsBadDistancesAndNoise) {
  DbfParams params;
  params.subcells = 3;
  DiscreteBayesFilter f(from_rows({"....."}), params);
  const std::vector<double> before = flatten(f);
  EXPECT_THROW(f.predict_travel(-0.1, 0.0), std::invalid_argument);
  EXPECT_THROW(f.predict_travel(std::numeric_limits<double>::quiet_NaN(), 0.0), std::invalid_argument);
  EXPECT_THROW(f.predict_travel(DiscreteBayesFilter::kMaxTravelCells + 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(f.predict_travel(1.0, -0.01), std::invalid_argument);
  EXPECT_THROW(f.predict_travel(1.0, std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_EQ(flatten(f), before);
}

TEST(DiscreteBayesFilterSubcells, RejectsBadSubcellCounts) {
  DbfParams params;
  for (const int s : {0, 5, -1}) {
    params.subcells = s;
    EXPECT_THROW(DiscreteBayesFilter(from_rows({"..."}), params), std::invalid_argument) << s;
  }
  params.subcells = 2;
  params.patch_cells = 7;  // a 9x9 window does not fit the 64-bit neighbourhood code
  EXPECT_THROW(DiscreteBayesFilter(from_rows({"..."}), params), std::invalid_argument);
}

TEST(DiscreteBayesFilterSubcells, TurnsRotateTheCellViewsToo) {
  DbfParams params;
  params.subcells = 2;
  DiscreteBayesFilter f(from_rows({"....", "...."}), params);
  f.predict_travel(1.0, 0.0);  // the layers now differ: each has moved along its heading
  std::vector<std::vector<double>> before;
  for (int l = 0; l < 4; ++l) before.emplace_back(f.belief(l).begin(), f.belief(l).end());
  f.predict_turn(Turn::kLeft);
  for (int l = 0; l < 4; ++l) {
    const auto got = f.belief(static_cast<int>(turned_left(static_cast<Heading>(l))));
    EXPECT_EQ(std::vector<double>(got.begin(), got.end()), before[static_cast<std::size_t>(l)]) << l;
  }
}

// --- Allocation --------------------------------------------------------------------------------

void* volatile g_escape = nullptr;  // keeps the positive control's allocation observable

TEST(DiscreteBayesFilterAllocation, HotPathDoesNotAllocate) {
  {
    const std::size_t before = testing::allocations_on_this_thread();
    auto probe = std::make_unique<int>(1);
    g_escape = probe.get();
    ASSERT_EQ(testing::allocations_on_this_thread() - before, 1u) << "the counter does not count";
  }
  std::mt19937 rng(11);
  const CoarseMap map = random_map(64, 64, rng);
  DiscreteBayesFilter f(map, DbfParams{});
  const LocalOccupancy obs = random_obs(128, ObsKind::kSoft, rng);
  std::array<Hypothesis, 16> top{};
  double sink = 0.0;

  const std::size_t before = testing::allocations_on_this_thread();
  for (int t = 0; t < 3; ++t) {
    f.measure(obs);
    f.predict_forward(0.6);
    f.predict_turn(Turn::kLeft);
    f.predict_turn(Turn::kRight);
    f.mix_uniform(0.01);
    sink += f.best().p + static_cast<double>(f.top_k(top)) + f.entropy() + f.mass_of({3, 3});
    f.reset_uniform();
  }
  const std::size_t allocations = testing::allocations_on_this_thread() - before;
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(sink, 0.0);
}

TEST(DiscreteBayesFilterAllocation, SubcellHotPathDoesNotAllocate) {
  std::mt19937 rng(12);
  const CoarseMap map = random_map(32, 32, rng);
  DbfParams params;
  params.subcells = 3;
  params.patch_cells = 5;
  DiscreteBayesFilter f(map, params);
  const LocalOccupancy obs = random_obs(128, ObsKind::kBinary, rng);
  std::array<Hypothesis, 16> top{};
  double sink = 0.0;

  const std::size_t before = testing::allocations_on_this_thread();
  for (int t = 0; t < 3; ++t) {
    f.measure(obs);
    f.predict_travel(1.05, 0.03);
    f.predict_forward(0.6);
    f.predict_turn(Turn::kLeft);
    f.mix_uniform(0.01);
    sink += f.best().p + static_cast<double>(f.top_k(top)) + f.entropy() + f.mass_of({3, 3});
  }
  EXPECT_EQ(testing::allocations_on_this_thread() - before, 0u);
  EXPECT_GT(sink, 0.0);
}

}  // namespace
}  // namespace cmn
