// What one CMN step measured, drawn into a local grid: the LiDAR's, the depth views', both.

#include "estimators/observation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "estimators/discrete_bayes_filter.hpp"
#include "estimators/scale_bank.hpp"
#include "tests/support/map_text.hpp"

namespace cmn {
namespace {

constexpr double kPi = std::numbers::pi;

float at(const LocalOccupancy& g, double x_m, double y_m) {
  const Eigen::Vector2i px = g.pixel_of({x_m, y_m});
  return g.at(px.x(), px.y());
}

// A LiDAR scan of a round room of `radius_m`, with a table leg at (0, leg_y_m) when given.
Scan room_scan(double radius_m, double leg_y_m = 0.0) {
  Scan s;
  for (int i = 0; i < 720; ++i) {
    const double a = -kPi + i * kPi / 360.0;
    s.angles_rad.push_back(static_cast<float>(a));
    const bool leg = leg_y_m != 0.0 && std::abs(a - kPi / 2) < 0.02;
    s.ranges_m.push_back(static_cast<float>(leg ? leg_y_m : radius_m));
  }
  return s;
}

// A depth view's rays over [a0, a1] (robot frame), free out to free_m, an obstacle at obstacle_m.
DepthRays view_rays(double a0, double a1, double free_m, double obstacle_m) {
  DepthRays r;
  for (int b = static_cast<int>((a0 + kPi) / r.bin_rad); b <= static_cast<int>((a1 + kPi) / r.bin_rad); ++b) {
    r.bin.push_back(b);
    r.free_m.push_back(static_cast<float>(free_m));
    r.obstacle_m.push_back(static_cast<float>(obstacle_m));
  }
  return r;
}

TEST(Observation, TheLidarAloneIsTheScansGrid) {
  const Scan scan = room_scan(0.5);
  LocalOccupancy a(LocalOccupancyParams{128, 0.01}), b(LocalOccupancyParams{128, 0.01});
  ObservationDrawer drawer;
  drawer.draw(Observation{&scan, {}}, 1.0, a);
  scan_to_local_occupancy(scan, {}, b);
  EXPECT_EQ(a.data(), b.data());
}

// Fused: the LiDAR's leg and the camera's table top both count, and nothing is unknown (the
// LiDAR saw all round).
TEST(Observation, FusedKeepsTheLidarsLegAndTheCamerasTableTop) {
  const Scan scan = room_scan(0.6, 0.3);
  const DepthRays ahead = view_rays(-0.7, 0.7, 0.35, 0.35);  // a table top 0.35 m ahead
  const PlacedDepthView view{&ahead, 0.0};
  LocalOccupancy g(LocalOccupancyParams{128, 0.01});
  ObservationDrawer drawer;
  drawer.draw(Observation{&scan, {&view, 1}}, 1.0, g);
  EXPECT_EQ(at(g, 0.0, 0.35), 0.0f) << "the leg";
  EXPECT_EQ(at(g, 0.4, 0.0), 0.0f) << "the table top";
  EXPECT_EQ(at(g, 0.2, 0.0), 1.0f);
  EXPECT_EQ(at(g, -0.3, 0.0), 1.0f) << "behind: the LiDAR's free space";
  for (const float v : g.data()) ASSERT_NE(v, kOccupancyUnknown);
}

// Depth alone: unknown where no view looked, and the corner fill for a corner that is mostly wall
// (off: the corner stays as seen).
TEST(Observation, DepthAloneIsPartialAndGetsTheCornerFill) {
  // Walls 0.45 m ahead and 0.45 m to the left, seen by two views: the front-left corner holds them.
  const DepthRays ahead = view_rays(-0.7, 0.7, 0.45, 0.45);
  const std::vector<PlacedDepthView> views = {{&ahead, 0.0}, {&ahead, kPi / 2}};
  LocalOccupancy filled(LocalOccupancyParams{128, 0.01}), raw(LocalOccupancyParams{128, 0.01});
  ObservationDrawer with_fill;
  with_fill.draw(Observation{nullptr, views}, 1.0, filled);
  ObservationDrawParams off;
  off.fill_corners = false;
  ObservationDrawer without(off);
  without.draw(Observation{nullptr, views}, 1.0, raw);
  EXPECT_EQ(at(raw, -0.3, 0.0), kOccupancyUnknown) << "behind";
  EXPECT_EQ(at(raw, 0.6, 0.6), kOccupancyUnknown) << "the gap between the two views, in the corner";
  EXPECT_EQ(at(filled, 0.6, 0.6), 0.0f) << "filled";
  EXPECT_EQ(at(filled, -0.6, -0.6), kOccupancyUnknown) << "an empty corner is left alone";
  // Nothing at all: all unknown.
  LocalOccupancy none(LocalOccupancyParams{32, 0.01});
  with_fill.draw(Observation{}, 1.0, none);
  for (const float v : none.data()) ASSERT_EQ(v, kOccupancyUnknown);
}

TEST(Observation, StretchScalesTheScansSideAxisAndABadOneIsRefused) {
  Scan s;
  // Three beams a little apart to the left (one ray's pixels would sit either side of x = 0).
  s.angles_rad = {static_cast<float>(kPi / 2 - 0.03), static_cast<float>(kPi / 2), static_cast<float>(kPi / 2 + 0.03), 0.0f};
  s.ranges_m = {0.2f, 0.2f, 0.2f, 0.2f};
  LocalOccupancy g(LocalOccupancyParams{128, 0.01});
  ObservationDrawer drawer;
  drawer.draw(Observation{&s, {}}, 2.0, g);
  EXPECT_EQ(at(g, 0.0, 0.35), 1.0f);
  EXPECT_EQ(at(g, 0.0, 0.45), 0.0f);
  EXPECT_EQ(at(g, 0.25, 0.0), 0.0f);
  EXPECT_THROW(drawer.draw(Observation{&s, {}}, 0.0, g), std::invalid_argument);
  EXPECT_THROW(drawer.draw(Observation{&s, {}}, NAN, g), std::invalid_argument);
  ObservationDrawParams bad;
  bad.corners.occupied_fraction = 1.5;
  EXPECT_THROW(ObservationDrawer{bad}, std::invalid_argument);
}

// The bank draws the observation per scale and hands it to each layer's filter: with one scale it
// is one filter measuring the drawn grid, unknown pixels and all.
TEST(Observation, TheScaleBankMeasuresTheDrawnGrid) {
  const CoarseMap room = cmn::testing::from_rows({
      "##########",
      "#........#",
      "#...##...#",
      "#........#",
      "##########",
  });
  DbfParams fp;
  fp.patch_cells = 5;
  fp.subcells = 2;
  ScaleBankParams one;
  one.min_m_per_cell = one.max_m_per_cell = 0.4;
  const LocalOccupancyParams grid{128, 5 * 0.4 / 128};
  ScaleBank bank(room, fp, one, grid, 0.4, {});
  DiscreteBayesFilter plain(room, fp);
  const DepthRays ahead = view_rays(-0.7, 0.7, 0.5, 0.5), left = view_rays(-0.7, 0.7, 0.9, INFINITY);
  const std::vector<PlacedDepthView> views = {{&ahead, 0.0}, {&left, kPi / 2}};
  const Observation obs{nullptr, views};
  bank.measure(obs);
  LocalOccupancy drawn(grid);
  ObservationDrawer().draw(obs, 1.0, drawn);
  plain.measure(drawn);
  const DiscreteBayesFilter& layer = bank.layer(0);
  for (int l = 0; l < 4; ++l) {
    const auto a = layer.fine_belief(l), b = plain.fine_belief(l);
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-12) << "layer " << l << " state " << i;
  }
  // A bad view is refused before any belief changed.
  const std::vector<double> before(layer.fine_belief(0).begin(), layer.fine_belief(0).end());
  const PlacedDepthView broken{nullptr, 0.0};
  EXPECT_THROW(bank.measure(Observation{nullptr, {&broken, 1}}), std::invalid_argument);
  const auto after = bank.layer(0).fine_belief(0);
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_EQ(after[i], before[i]);
}

}  // namespace
}  // namespace cmn

namespace cmn {
namespace {

// A metric grid (an RGB network's 1.28 m at 1 cm / px): free but an obstacle 0.3-0.4 m ahead
// across the robot's path, and unknown on its right.
LocalOccupancy network_grid() {
  LocalOccupancy g(LocalOccupancyParams{128, 0.01}, 1.0f);
  for (int r = 0; r < 128; ++r)
    for (int c = 0; c < 128; ++c) {
      const double x = (c + 0.5 - 64) * 0.01, y = (64 - r - 0.5) * 0.01;
      if (x > 0.3 && x < 0.4 && std::abs(y) < 0.2) g.set(r, c, 0.0f);
      if (y < -0.3) g.set(r, c, kOccupancyUnknown);
    }
  return g;
}

TEST(Observation, AMetricGridIsDrawnAtTheScaleAskedAndWhatItDoesNotCoverIsUnknown) {
  const LocalOccupancy net = network_grid();
  ObservationDrawer drawer;
  Observation obs;
  obs.grid = &net;
  EXPECT_FALSE(obs.empty());
  // Drawn into a 2.56 m grid at 2 cm / px: the same places in metres.
  LocalOccupancy out(LocalOccupancyParams{128, 0.02});
  drawer.draw(obs, 1.0, out);
  EXPECT_EQ(at(out, 0.35, 0.0), 0.0f);
  EXPECT_EQ(at(out, 0.2, 0.0), 1.0f);
  EXPECT_EQ(at(out, 0.0, -0.5), kOccupancyUnknown);  // unknown in the network's grid
  EXPECT_EQ(at(out, 1.0, 0.0), kOccupancyUnknown);   // beyond its 0.64 m half side
  EXPECT_EQ(at(out, 0.35, 0.7), kOccupancyUnknown);
  // Stretched: the side axis drawn twice as long (0.15 m to the side in the grid is 0.3 m).
  drawer.draw(obs, 2.0, out);
  EXPECT_EQ(at(out, 0.35, 0.3), 0.0f);
  EXPECT_EQ(at(out, 0.35, 0.5), 1.0f);
  EXPECT_THROW(drawer.draw(obs, 0.0, out), std::invalid_argument);
  EXPECT_THROW(draw_metric_grid(net, -1.0, true, out), std::invalid_argument);
}

TEST(Observation, AMetricGridVotesOverTheLidarsGridOccupiedWinsFreeFillsUnknown) {
  const LocalOccupancy net = network_grid();
  LocalOccupancy out(LocalOccupancyParams{128, 0.01}, kOccupancyUnknown);
  out.set(10, 10, 0.0f);  // something the other sensor saw, outside the network's obstacle
  const Eigen::Vector2i ahead = out.pixel_of({0.35, 0.0});
  out.set(ahead.x(), ahead.y(), 1.0f);  // the other sensor saw free where the network sees an obstacle
  draw_metric_grid(net, 1.0, false, out);
  EXPECT_EQ(out.at(ahead.x(), ahead.y()), 0.0f);  // occupied wins
  EXPECT_EQ(at(out, 0.2, 0.0), 1.0f);            // free filled the unknown
  EXPECT_EQ(out.at(10, 10), 0.0f);               // the network's free does not clear it
  EXPECT_EQ(at(out, 0.0, -0.5), kOccupancyUnknown);
}

}  // namespace
}  // namespace cmn
