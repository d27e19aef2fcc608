#include "estimators/occupancy_fusion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/depth_render.hpp"

namespace cmn {
namespace {

using cmn::testing::Box;
constexpr double kPi = std::numbers::pi;

float at(const LocalOccupancy& g, double x_m, double y_m) {
  const Eigen::Vector2i px = g.pixel_of({x_m, y_m});
  return g.at(px.x(), px.y());
}

LocalOccupancy unknown_grid(int n = 8) { return LocalOccupancy({n, 0.1}, kOccupancyUnknown); }

TEST(OccupancyFusion, OccupiedWinsThenFreeAndUnseenHasNoVote) {
  LocalOccupancy a = unknown_grid(), b = unknown_grid(), out = unknown_grid();
  a.set(1, 1, 0.0f);
  a.set(2, 2, 1.0f);
  b.set(1, 1, 1.0f);
  b.set(3, 3, 1.0f);
  b.set(4, 4, 0.0f);
  fuse_same_frame(a, b, out);
  EXPECT_EQ(out.at(1, 1), 0.0f);
  EXPECT_EQ(out.at(2, 2), 1.0f) << "seen free by one, unseen by the other: free";
  EXPECT_EQ(out.at(3, 3), 1.0f);
  EXPECT_EQ(out.at(4, 4), 0.0f);
  EXPECT_EQ(out.at(5, 5), kOccupancyUnknown);
  fuse_same_frame(a, b, a);  // in place
  EXPECT_EQ(a.at(4, 4), 0.0f);
  LocalOccupancy other({16, 0.1});
  EXPECT_THROW(fuse_same_frame(a, other, out), std::invalid_argument);
}

TEST(OccupancyFusion, AViewTakenTurnedLeftLandsOnTheLeft) {
  LocalOccupancy view({64, 0.01}, kOccupancyUnknown), out({64, 0.01});
  const Eigen::Vector2i ahead = view.pixel_of({0.2, 0.0});
  view.set(ahead.x(), ahead.y(), 0.0f);
  const LocalOccupancy* views[] = {&view};
  const double yaw[] = {kPi / 2};
  fuse_views(views, yaw, out);
  EXPECT_EQ(at(out, 0.0, 0.205), 0.0f);  // what was ahead after a left quarter turn is to the left
  EXPECT_EQ(at(out, 0.2, 0.0), kOccupancyUnknown);
  const double two[] = {0.0, 1.0};
  EXPECT_THROW(fuse_views(views, two, out), std::invalid_argument);
  const double bad[] = {std::nan("")};
  EXPECT_THROW(fuse_views(views, bad, out), std::invalid_argument);
}

// A box turned by k quarter turns clockwise: the world as the robot sees it after turning left
// k quarter turns.
Box turned(const Box& b, int k) {
  Box r = b;
  for (int i = 0; i < k; ++i) r = {r.y0, r.y1, -r.x1, -r.x0, r.z0, r.z1};
  return r;
}

// A pivot panorama in a corner (walls 0.5 m ahead and 0.5 m left, nothing else that returns
// light: no floor in the image) with a camera narrower than 90 degrees: four views leave gaps on
// the diagonals; the corner fill closes the three corners the walls reach and leaves the open one.
TEST(OccupancyFusion, APanoramaOfFourViewsAndTheCornerFill) {
  DepthOccupancyParams p;
  p.intrinsics = {500.0, 500.0, 423.4, 240.0};  // 80.6 degrees across
  p.mount.z_m = 0.3;
  DepthOccupancy camera(p, 848, 480);
  const std::vector<Box> walls{{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}, {-3.0, 3.0, 0.5, 0.6, 0.0, 2.0}};
  std::vector<LocalOccupancy> views(4);
  std::vector<const LocalOccupancy*> ptrs;
  std::vector<double> yaws;
  for (int k = 0; k < 4; ++k) {
    std::vector<Box> seen;
    for (const Box& b : walls) seen.push_back(turned(b, k));
    const auto frame = cmn::testing::render_depth(seen, p.intrinsics, p.mount, 848, 480, 10.0, false);
    camera.build(frame.view(), views[static_cast<std::size_t>(k)]);
    ptrs.push_back(&views[static_cast<std::size_t>(k)]);
    yaws.push_back(k * kPi / 2);
  }
  LocalOccupancy pano;
  fuse_views(ptrs, yaws, pano);
  EXPECT_EQ(at(pano, 0.3, 0.0), 1.0f);
  EXPECT_EQ(at(pano, 0.0, 0.3), 1.0f);
  EXPECT_EQ(at(pano, 0.55, 0.0), 0.0f);   // the wall ahead
  EXPECT_EQ(at(pano, 0.0, 0.55), 0.0f);   // the wall on the left, seen by the second view
  EXPECT_EQ(at(pano, -0.5, 0.0), kOccupancyUnknown) << "nothing returns behind";
  EXPECT_EQ(at(pano, 0.3, 0.3), kOccupancyUnknown) << "the gap between the first two views";
  EXPECT_EQ(at(pano, -0.3, -0.3), kOccupancyUnknown);
  EXPECT_EQ(fill_corners(pano), 3);
  EXPECT_EQ(at(pano, 0.3, 0.3), 0.0f) << "the walled corner filled";
  EXPECT_EQ(at(pano, 0.6, 0.6), 0.0f);
  EXPECT_EQ(at(pano, 0.4, -0.4), 0.0f) << "the wall ahead reaches the front right corner";
  EXPECT_EQ(at(pano, -0.3, -0.3), kOccupancyUnknown) << "the open corner is left alone";
  EXPECT_EQ(at(pano, 0.3, 0.0), 1.0f) << "outside the corners nothing changes";
}

TEST(OccupancyFusion, CornerFillThresholdAndBadParams) {
  LocalOccupancy g({30, 0.01});  // all free; corners of 10 x 10 px
  for (int r = 0; r < 10; ++r) g.set(r, 0, 0.0f);  // one column of the top-left corner: 10%
  EXPECT_EQ(fill_corners(g), 0);
  for (int r = 0; r < 10; ++r) g.set(r, 1, 0.0f);
  for (int r = 0; r < 10; ++r) g.set(r, 2, 0.0f);  // 30%
  EXPECT_EQ(fill_corners(g), 1);
  EXPECT_EQ(g.at(9, 9), 0.0f);
  EXPECT_EQ(g.at(10, 10), 1.0f);
  CornerFillParams bad;
  bad.corner_fraction = 0.7;
  try {
    fill_corners(g, bad);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("corner_fraction"), std::string::npos);
  }
  bad = {};
  bad.occupied_fraction = 1.0;
  EXPECT_THROW(fill_corners(g, bad), std::invalid_argument);
}

}  // namespace
}  // namespace cmn
