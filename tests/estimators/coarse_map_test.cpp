#include "estimators/coarse_map.hpp"

#include <gtest/gtest.h>

#include "tests/support/map_text.hpp"

#include <stdexcept>

#include "estimators/local_occupancy.hpp"
#include "estimators/pose.hpp"

namespace cmn {
namespace {

using cmn::testing::from_rows;

TEST(CoarseMap, HeadingsFollowTheDesignConventions) {
  const CellIndex c{5, 5};
  EXPECT_EQ(step(c, Heading::kEast), (CellIndex{5, 6}));
  EXPECT_EQ(step(c, Heading::kNorth), (CellIndex{4, 5}));
  EXPECT_EQ(step(c, Heading::kWest), (CellIndex{5, 4}));
  EXPECT_EQ(step(c, Heading::kSouth), (CellIndex{6, 5}));
  EXPECT_EQ(turned_left(Heading::kEast), Heading::kNorth);
  EXPECT_EQ(turned_left(Heading::kSouth), Heading::kEast);
  EXPECT_EQ(turned_right(Heading::kEast), Heading::kSouth);
  EXPECT_EQ(turned_right(Heading::kNorth), Heading::kEast);
}

TEST(CoarseMap, RejectsAbsurdSizes) {
  EXPECT_THROW(CoarseMap(0, 5), std::invalid_argument);
  EXPECT_THROW(CoarseMap(5, CoarseMap::kMaxSideCells + 1), std::invalid_argument);
  EXPECT_NO_THROW(CoarseMap(1, 1));
}

TEST(CoarseMap, BoundsAndNeighbours) {
  const CoarseMap m = from_rows({"..#", "...", "#.."});
  EXPECT_TRUE(m.in_bounds({0, 0}));
  EXPECT_FALSE(m.in_bounds({-1, 0}));
  EXPECT_FALSE(m.in_bounds({0, 3}));
  EXPECT_FALSE(m.is_free({0, 2}));
  EXPECT_FALSE(m.is_free({3, 0}));  // outside reads as occupied
  std::array<CellIndex, 4> nb{};
  EXPECT_EQ(m.neighbours4({0, 0}, nb), 2);
  EXPECT_EQ(nb[0], (CellIndex{0, 1}));  // E first
  EXPECT_EQ(nb[1], (CellIndex{1, 0}));  // then S (N and W are outside)
  EXPECT_EQ(m.neighbours4({1, 1}, nb), 4);
}

TEST(CoarseMap, CountsAndUnknownPolicy) {
  const CoarseMap m = from_rows({"?.#", "..."});
  EXPECT_TRUE(m.has_unknown());
  EXPECT_EQ(m.count(Cell::kFree), 4u);
  EXPECT_DOUBLE_EQ(m.free_fraction(), 4.0 / 6.0);
  EXPECT_EQ(m.with_unknown_as(UnknownPolicy::kAsOccupied).count(Cell::kOccupied), 2u);
  EXPECT_EQ(m.with_unknown_as(UnknownPolicy::kAsFree).count(Cell::kFree), 5u);
  EXPECT_EQ(m.with_unknown_as(UnknownPolicy::kKeep), m);
}

TEST(CoarseMap, FreeComponentsAreFourConnectedAndDeterministic) {
  const CoarseMap m = from_rows({
      "..#..",
      "..#..",
      "#####",
      ".#...",
  });
  const FreeComponents fc = free_components(m);
  ASSERT_EQ(fc.count(), 4u);
  EXPECT_EQ(fc.sizes[0], 4u);  // top-left block
  EXPECT_EQ(fc.sizes[1], 4u);  // top-right block
  EXPECT_EQ(fc.sizes[2], 1u);  // (3,0)
  EXPECT_EQ(fc.sizes[3], 3u);
  EXPECT_EQ(fc.largest(), 0);
  EXPECT_EQ(fc.label[m.index({0, 0})], 0);
  EXPECT_EQ(fc.label[m.index({2, 0})], -1);
  // Diagonal contact does not connect.
  const FreeComponents diag = free_components(from_rows({".#", "#."}));
  EXPECT_EQ(diag.count(), 2u);
  EXPECT_EQ(free_components(from_rows({"##"})).largest(), -1);
}

TEST(Pose2, ComposeInverseBetween) {
  const Pose2 a(1.0, 2.0, std::numbers::pi / 2);
  const Pose2 b(1.0, 0.0, 0.0);
  const Pose2 ab = a * b;
  EXPECT_NEAR(ab.x(), 1.0, 1e-12);
  EXPECT_NEAR(ab.y(), 3.0, 1e-12);
  const Pose2 id = a * a.inverse();
  EXPECT_NEAR(id.x(), 0.0, 1e-12);
  EXPECT_NEAR(id.y(), 0.0, 1e-12);
  EXPECT_NEAR(id.yaw_rad, 0.0, 1e-12);
  const Pose2 d = a.between(ab);
  EXPECT_NEAR(d.x(), 1.0, 1e-12);
  EXPECT_NEAR(d.y(), 0.0, 1e-12);
  EXPECT_NEAR(wrap_angle_rad(3 * std::numbers::pi), -std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle_rad(-0.25), -0.25, 1e-15);
}

TEST(LocalOccupancy, RobotAtCentreFacingEast) {
  const LocalOccupancy lo;
  EXPECT_EQ(lo.size_px(), 128);
  EXPECT_DOUBLE_EQ(lo.side_m(), 1.28);
  EXPECT_EQ(lo.pixel_of({0.005, 0.005}), Eigen::Vector2i(63, 64));
  // 0.3 m ahead is to the right in the image, 0.3 m to the left is up.
  EXPECT_EQ(lo.pixel_of({0.305, 0.0}), Eigen::Vector2i(64, 94));
  EXPECT_EQ(lo.pixel_of({0.0, 0.305}), Eigen::Vector2i(33, 64));
  EXPECT_THROW(LocalOccupancy(LocalOccupancyParams{4, 0.01}), std::invalid_argument);
  EXPECT_THROW(LocalOccupancy(LocalOccupancyParams{128, 0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
