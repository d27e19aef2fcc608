#include "daemon/planning/information_explorer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>

#include "tests/support/map_text.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;

// Two corridors that look alike cell by cell, except for the opening below the upper one at
// column 5. Seen through a 3 x 3 patch, a robot in either corridor away from column 5 sees the
// same thing.
const CoarseMap kTwins = from_rows({
    "############",
    "#..........#",
    "#####.######",
    "############",
    "#..........#",
    "############",
});

InformationExplorerParams small_patch() {
  InformationExplorerParams p;
  p.patch_cells = 3;
  p.horizon_steps = 6;
  return p;
}

TEST(InformationExplorer, DrivesOnWhenAheadTheHypothesesWouldSeeDifferentThings) {
  InformationExplorer ex(kTwins, small_patch());
  const std::array<Hypothesis, 2> split{{{Heading::kEast, {1, 1}, 0.5}, {Heading::kEast, {4, 1}, 0.5}}};
  const auto c = ex.choose(split, true);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->action, Action::kForward);
  EXPECT_NEAR(c->information_nats, std::log(2.0), 1e-12);
  // Turning north or south faces a wall in both corridors: nothing told apart.
  EXPECT_EQ(ex.last_information()[1], 0.0);
  EXPECT_EQ(ex.last_information()[2], 0.0);
}

TEST(InformationExplorer, TurnsTowardTheViewThatTellsThemApart) {
  InformationExplorer ex(kTwins, small_patch());
  // Facing north at column 3: straight on is a wall in both; east passes the opening, west not.
  const std::array<Hypothesis, 2> split{{{Heading::kNorth, {1, 3}, 0.5}, {Heading::kNorth, {4, 3}, 0.5}}};
  const auto c = ex.choose(split, true);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->action, Action::kTurnRight);
  EXPECT_NEAR(c->information_nats, std::log(2.0), 1e-12);
  EXPECT_EQ(ex.last_information()[0], 0.0);
  EXPECT_EQ(ex.last_information()[1], 0.0);
}

TEST(InformationExplorer, SaysNothingWhenNoPlanTellsThemApart) {
  InformationExplorer ex(kTwins, small_patch());
  const std::array<Hypothesis, 2> split{{{Heading::kEast, {1, 1}, 0.5}, {Heading::kEast, {4, 1}, 0.5}}};
  // With the way ahead blocked in the world, only the turns are left, and they see walls alike.
  EXPECT_FALSE(ex.choose(split, false).has_value());
  // One hypothesis: nothing to tell apart.
  EXPECT_FALSE(ex.choose(std::span(split).first(1), true).has_value());
}

TEST(InformationExplorer, MassWeighsThePartition) {
  InformationExplorer ex(kTwins, small_patch());
  const std::array<Hypothesis, 2> lopsided{{{Heading::kEast, {1, 1}, 0.9}, {Heading::kEast, {4, 1}, 0.1}}};
  const auto c = ex.choose(lopsided, true);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->information_nats, -(0.9 * std::log(0.9) + 0.1 * std::log(0.1)), 1e-12);
}

TEST(InformationExplorer, RefusesParametersOutOfRange) {
  InformationExplorerParams p;
  p.hypotheses = 1;
  EXPECT_THROW(InformationExplorer(kTwins, p), std::invalid_argument);
  p = {};
  p.horizon_steps = 0;
  EXPECT_THROW(InformationExplorer(kTwins, p), std::invalid_argument);
  p = {};
  p.patch_cells = 4;
  EXPECT_THROW(InformationExplorer(kTwins, p), std::invalid_argument);
  p = {};
  p.turn_margin_nats = -1.0;
  EXPECT_THROW(InformationExplorer(kTwins, p), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
