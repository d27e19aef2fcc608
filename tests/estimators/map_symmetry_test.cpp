#include "estimators/map_symmetry.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/world_map.hpp"
#include "tests/support/map_text.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;

TEST(MapSymmetry, AHalfTurnSymmetricRoomHasItsTwin) {
  const CoarseMap room = from_rows({
      "#########",
      "#.......#",
      "#.#...#.#",
      "#.......#",
      "#########",
  });
  const std::vector<MapTwin> twins = find_map_twins(room);
  ASSERT_EQ(twins.size(), 1u) << "a 3 x 7 room is not symmetric under a quarter turn";
  const MapTwin& t = twins[0];
  EXPECT_EQ(t.quarter_turns, 2);
  EXPECT_EQ(t.agreement, 1.0);
  EXPECT_EQ(t.apply(CellIndex{1, 1}), (CellIndex{3, 7})) << "corner to opposite corner";
  EXPECT_EQ(t.apply(CellIndex{2, 2}), (CellIndex{2, 6})) << "pillar to pillar";
  EXPECT_EQ(t.apply(Heading::kEast), Heading::kWest);
  EXPECT_EQ(t.apply(Heading::kNorth), Heading::kSouth);
}

TEST(MapSymmetry, ASquareWithFourFoldSymmetryHasThreeTwins) {
  const CoarseMap square = from_rows({"#####", "#...#", "#.#.#", "#...#", "#####"});
  const std::vector<MapTwin> twins = find_map_twins(square);
  ASSERT_EQ(twins.size(), 3u);
  for (const MapTwin& t : twins) {
    EXPECT_EQ(t.apply(CellIndex{2, 2}), (CellIndex{2, 2})) << "the centre stays";
    EXPECT_EQ(t.agreement, 1.0);
  }
  const MapTwin& quarter = twins[0].quarter_turns == 1 ? twins[0] : twins[1].quarter_turns == 1 ? twins[1] : twins[2];
  ASSERT_EQ(quarter.quarter_turns, 1);
  EXPECT_EQ(quarter.apply(Heading::kEast), Heading::kNorth);
  EXPECT_EQ(quarter.apply(CellIndex{1, 3}), (CellIndex{1, 1})) << "top right to top left, counter-clockwise";
}

TEST(MapSymmetry, OneAsymmetricFeatureBreaksATwinBelowTheThreshold) {
  const CoarseMap room = from_rows({
      "#########",
      "#.......#",
      "#.##..#.#",
      "#.......#",
      "#########",
  });
  EXPECT_TRUE(find_map_twins(room, 0.99).empty());
  EXPECT_EQ(find_map_twins(room, 0.9).size(), 1u) << "18 of 19 free cells still agree";
}

TEST(MapSymmetry, TheTurtleBot3WorldIsHalfTurnSymmetricAndAHouseIsNot) {
  DeriveParams dp;
  dp.cell_size_m = 0.4;
  const std::string tb3_yaml = std::string(CMN_SHARED_MAPS) + "/tb3_world/map.yaml";
  if (!std::filesystem::exists(tb3_yaml)) GTEST_SKIP() << tb3_yaml << " is not available";
  const CoarseMap tb3 = derive_coarse_map(load_world_map(tb3_yaml), dp).map;
  const std::vector<MapTwin> twins = find_map_twins(tb3);
  ASSERT_FALSE(twins.empty());
  EXPECT_EQ(twins[0].quarter_turns, 2);
  const CoarseMap house =
      derive_coarse_map(load_world_map(std::string(CMN_SOURCE_DIR) + "/configs/maps/aws_small_house.yaml"), dp).map;
  EXPECT_TRUE(find_map_twins(house).empty());
}

TEST(MapSymmetry, RejectsBadThresholds) {
  const CoarseMap room = from_rows({"###", "#.#", "###"});
  EXPECT_THROW(find_map_twins(room, 0.0), std::invalid_argument);
  EXPECT_THROW(find_map_twins(room, 1.5), std::invalid_argument);
  EXPECT_THROW(find_map_twins(room, 0.9, -1), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
