#include "estimators/depth_occupancy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/depth_render.hpp"

// tests/support/counting_new.hpp is included once per binary (by another test).
namespace cmn::testing {
extern constinit thread_local std::size_t g_allocations_on_this_thread;
}

namespace cmn {
namespace {

using cmn::testing::Box;
using cmn::testing::d435_848x480;
using cmn::testing::render_depth;

constexpr int kW = 848, kH = 480;

DepthOccupancyParams level_camera(double height_m = 0.3) {
  DepthOccupancyParams p;
  p.intrinsics = d435_848x480();
  p.mount.z_m = height_m;
  return p;
}

float at(const LocalOccupancy& g, double x_m, double y_m) {
  const Eigen::Vector2i px = g.pixel_of({x_m, y_m});
  return g.at(px.x(), px.y());
}

std::string what(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

// A wall 0.5 m ahead, the camera level at 0.3 m: free up to it, occupied from it outward, unknown
// behind the robot and beside the 90 degree field of view.
TEST(DepthOccupancy, AWallAheadIsFreeUpToItOccupiedBehindItAndUnknownOutsideTheView) {
  const DepthOccupancyParams p = level_camera();
  const auto frame = render_depth({{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}}, p.intrinsics, p.mount, kW, kH);
  DepthOccupancy occ(p, kW, kH);
  LocalOccupancy grid;
  const DepthOccupancyStats s = occ.build(frame.view(), grid);
  EXPECT_GT(s.obstacle_pixels, kW * kH / 2);
  EXPECT_EQ(s.floor_pixels + s.above_pixels + s.obstacle_pixels, s.valid_pixels);
  EXPECT_EQ(at(grid, 0.3, 0.0), 1.0f);
  EXPECT_EQ(at(grid, 0.3, 0.2), 1.0f);    // 34 degrees left: in view
  EXPECT_EQ(at(grid, 0.45, -0.3), 1.0f);  // 34 degrees right
  EXPECT_EQ(at(grid, 0.52, 0.0), 0.0f);
  EXPECT_EQ(at(grid, 0.62, 0.3), 0.0f);  // behind the wall, out to the edge
  EXPECT_EQ(at(grid, 0.3, 0.45), kOccupancyUnknown);   // 56 degrees left: outside the view
  EXPECT_EQ(at(grid, -0.3, 0.0), kOccupancyUnknown);   // behind the camera
  EXPECT_EQ(at(grid, 0.1, -0.3), kOccupancyUnknown);
}

TEST(DepthOccupancy, NoDepthIsUnknownNotFree) {
  const DepthOccupancyParams p = level_camera();
  DepthOccupancy occ(p, kW, kH);
  LocalOccupancy grid;
  cmn::testing::DepthFrame blank;
  blank.width_px = kW;
  blank.height_px = kH;
  blank.bytes.assign(2 * kW * kH, 0);
  const DepthOccupancyStats s = occ.build(blank.view(), grid);
  EXPECT_EQ(s.valid_pixels, 0);
  EXPECT_EQ(s.rays, 0);
  for (const float v : grid.data()) ASSERT_EQ(v, kOccupancyUnknown);
  // Holes in the left half of the image (the robot's left): unknown there, the right side seen.
  auto frame = render_depth({{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}}, p.intrinsics, p.mount, kW, kH);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW / 2; ++u) frame.bytes[2 * (static_cast<std::size_t>(v) * kW + u)] = frame.bytes[2 * (static_cast<std::size_t>(v) * kW + u) + 1] = 0;
  occ.build(frame.view(), grid);
  EXPECT_EQ(at(grid, 0.3, 0.2), kOccupancyUnknown);
  EXPECT_EQ(at(grid, 0.3, -0.2), 1.0f);
  // Beyond the trusted range is no data too: the same wall at 4 m leaves the grid unknown.
  const auto far = render_depth({{4.0, 4.1, -9.0, 9.0, 0.0, 3.0}}, p.intrinsics, p.mount, kW, kH, 10.0, false);
  EXPECT_EQ(occ.build(far.view(), grid).valid_pixels, 0);
  EXPECT_EQ(at(grid, 0.3, 0.0), kOccupancyUnknown);
}

// The floor is not an obstacle; a table top the LiDAR plane passes under is, and with a band
// that ends below it, it is not.
TEST(DepthOccupancy, TheFloorIsFreeAndATableTopIsAnObstacle) {
  DepthOccupancyParams p = level_camera();
  p.mount.pitch_rad = 0.3;  // looking down: the floor from 0.28 m on
  const auto floor = render_depth({}, p.intrinsics, p.mount, kW, kH);
  DepthOccupancy down(p, kW, kH);
  LocalOccupancy grid;
  const DepthOccupancyStats s = down.build(floor.view(), grid);
  EXPECT_EQ(s.obstacle_pixels, 0);
  EXPECT_GT(s.floor_pixels, kW * kH / 2);
  for (const float v : grid.data()) ASSERT_NE(v, 0.0f);
  EXPECT_EQ(at(grid, 0.5, 0.0), 1.0f);

  p = level_camera();
  const std::vector<Box> table{{0.8, 1.6, -0.6, 0.6, 0.70, 0.75}};  // a top, no legs, 0.7-0.75 m up
  const auto frame = render_depth(table, p.intrinsics, p.mount, kW, kH);
  LocalOccupancy wide({128, 0.02});  // 2.56 m across
  DepthOccupancy level(p, kW, kH);
  EXPECT_GT(level.build(frame.view(), wide).obstacle_pixels, 0);
  EXPECT_EQ(at(wide, 0.6, 0.0), 1.0f);
  EXPECT_EQ(at(wide, 0.85, 0.0), 0.0f);
  EXPECT_EQ(at(wide, 1.2, 0.1), 0.0f);
  p.max_height_m = 0.6;
  DepthOccupancy low_band(p, kW, kH);
  const DepthOccupancyStats low = low_band.build(frame.view(), wide);
  EXPECT_EQ(low.obstacle_pixels, 0);
  EXPECT_GT(low.above_pixels, 0);
  EXPECT_EQ(at(wide, 0.85, 0.0), 1.0f) << "under a band that ends below the top, the top is not in the way";
}

// On walls (no floor in view) the image path marks what the thesis's cloud method marks.
TEST(DepthOccupancy, AgreesWithTheThesisCloudMethodWhereItSees) {
  const DepthOccupancyParams p = level_camera();
  const std::vector<Box> walls{{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}, {0.0, 0.6, -0.45, -0.35, 0.0, 2.0}};
  const auto frame = render_depth(walls, p.intrinsics, p.mount, kW, kH);
  LocalOccupancy mine;
  DepthOccupancy(p, kW, kH).build(frame.view(), mine);
  // The cloud in the optical frame, as depth_image_proc would give it.
  std::vector<std::array<float, 3>> cloud;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const double z = frame.view().at(u, v) * 0.001;
      if (z <= 0.0) continue;
      cloud.push_back({static_cast<float>((u - p.intrinsics.ppx_px) / p.intrinsics.fx_px * z),
                       static_cast<float>((v - p.intrinsics.ppy_px) / p.intrinsics.fy_px * z), static_cast<float>(z)});
    }
  }
  LocalOccupancy thesis;
  thesis_cloud_to_local_occupancy(cloud, thesis);
  int both = 0, either = 0, known = 0;
  for (std::size_t i = 0; i < mine.data().size(); ++i) {
    if (mine.data()[i] == kOccupancyUnknown) continue;
    ++known;
    const bool a = mine.data()[i] == 0.0f, b = thesis.data()[i] == 0.0f;
    both += a && b ? 1 : 0;
    either += a || b ? 1 : 0;
  }
  ASSERT_GT(known, 3000);
  ASSERT_GT(either, 500);
  EXPECT_GT(static_cast<double>(both) / either, 0.9) << both << " of " << either;
}

TEST(DepthOccupancy, DecimationKeepsWhatItSees) {
  DepthOccupancyParams p = level_camera();
  p.decimation = 4;
  const auto frame = render_depth({{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}}, p.intrinsics, p.mount, kW, kH);
  LocalOccupancy grid;
  const DepthOccupancyStats s = DepthOccupancy(p, kW, kH).build(frame.view(), grid);
  EXPECT_LE(s.valid_pixels, kW * kH / 16);
  EXPECT_EQ(at(grid, 0.3, 0.0), 1.0f);
  EXPECT_EQ(at(grid, 0.55, 0.1), 0.0f);
  EXPECT_EQ(at(grid, -0.3, 0.0), kOccupancyUnknown);
}

TEST(DepthOccupancy, ThesisReferenceMarksAPointAndWhatLiesBehindIt) {
  LocalOccupancy g;  // 128 px at 0.01 m: centre (64, 64)
  const std::vector<std::array<float, 3>> one{{0.1f, 0.0f, 0.3f}};  // 0.1 m right, 0.3 m ahead
  thesis_cloud_to_local_occupancy(one, g);
  EXPECT_EQ(g.at(64 + 10, 64 + 30), 0.0f);
  EXPECT_EQ(g.at(64 + 20, 64 + 60), 0.0f);  // further along the same ray
  EXPECT_EQ(g.at(64 + 5, 64 + 15), 1.0f);   // in front of it
  EXPECT_EQ(g.at(64 - 10, 64 + 30), 1.0f);  // the mirror point on the left
}

TEST(DepthOccupancy, RefusesBadIntrinsicsACameraOutsideTheBandAndAWrongImage) {
  auto build_with = [](auto change) {
    return what([&] {
      DepthOccupancyParams p = level_camera();
      change(p);
      DepthOccupancy(p, kW, kH);
    });
  };
  EXPECT_NE(build_with([](auto& p) { p.intrinsics.fx_px = 0.0; }).find("fx_px"), std::string::npos);
  EXPECT_NE(build_with([](auto& p) { p.intrinsics.ppy_px = std::nan(""); }).find("finite"), std::string::npos);
  EXPECT_NE(build_with([](auto& p) { p.mount.z_m = 1.5; }).find("mount.z_m"), std::string::npos);
  EXPECT_NE(build_with([](auto& p) { p.max_depth_m = 0.1; }).find("max_depth_m"), std::string::npos);
  EXPECT_NE(build_with([](auto& p) { p.decimation = 0; }).find("decimation"), std::string::npos);
  EXPECT_NE(build_with([](auto& p) { p.bin_rad = 1.0; }).find("bin_rad"), std::string::npos);
  EXPECT_EQ(build_with([](auto&) {}), "accepted");
  EXPECT_NE(what([] { DepthOccupancy(level_camera(), 0, kH); }).find("image size"), std::string::npos);

  DepthOccupancy occ(level_camera(), kW, kH);
  LocalOccupancy grid;
  const auto small = render_depth({}, d435_848x480(), level_camera().mount, 424, 240);
  EXPECT_NE(what([&] { occ.build(small.view(), grid); }).find("expected 848 x 480"), std::string::npos);
  auto frame = render_depth({}, d435_848x480(), level_camera().mount, kW, kH);
  Z16View short_rows = frame.view();
  short_rows.stride_bytes = kW;
  EXPECT_NE(what([&] { occ.build(short_rows, grid); }).find("stride"), std::string::npos);
}

// A handful of rays around one azimuth, as one view: free to `free_m`, an obstacle at
// `obstacle_m` (inf: none).
DepthRays rays_at(double azimuth_rad, double free_m, double obstacle_m, double origin_x_m = 0.0) {
  DepthRays r;
  r.origin_x_m = origin_x_m;
  const int centre = static_cast<int>(std::floor((azimuth_rad + std::numbers::pi) / r.bin_rad));
  for (int b = centre - 5; b <= centre + 5; ++b) {
    r.bin.push_back(b);
    r.free_m.push_back(static_cast<float>(free_m));
    r.obstacle_m.push_back(static_cast<float>(obstacle_m));
  }
  return r;
}

// A view taken after a quarter turn left lands on the left of the measurement's frame, its camera
// turned with the robot about the centre.
TEST(DepthViews, AViewTakenAfterAQuarterTurnLandsOnTheLeft) {
  const DepthRays ahead = rays_at(0.0, 0.3, 0.3, 0.05);
  LocalOccupancy g(LocalOccupancyParams{128, 0.01});
  const PlacedDepthView view{&ahead, std::numbers::pi / 2};
  draw_depth_views({&view, 1}, 1.0, true, g);
  EXPECT_EQ(at(g, 0.0, 0.2), 1.0f) << "free on the way";
  EXPECT_EQ(at(g, 0.0, 0.40), 0.0f) << "the camera 5 cm left of the centre, the obstacle 30 cm beyond it";
  EXPECT_EQ(at(g, 0.0, 0.6), 0.0f) << "and what lies behind it";
  EXPECT_EQ(at(g, 0.3, 0.0), kOccupancyUnknown) << "ahead was not seen";
}

// Cells that are not square: the side axis drawn `stretch` times longer, the forward axis as is.
TEST(DepthViews, StretchScalesTheSideAxisOnly) {
  const DepthRays left = rays_at(std::numbers::pi / 2, 0.2, 0.2), ahead = rays_at(0.0, 0.2, 0.2);
  const std::vector<PlacedDepthView> views = {{&left, 0.0}, {&ahead, 0.0}};
  LocalOccupancy g(LocalOccupancyParams{128, 0.01});
  draw_depth_views(views, 2.0, true, g);
  EXPECT_EQ(at(g, 0.0, 0.35), 1.0f);
  EXPECT_EQ(at(g, 0.0, 0.45), 0.0f);
  EXPECT_EQ(at(g, 0.15, 0.0), 1.0f);
  EXPECT_EQ(at(g, 0.25, 0.0), 0.0f);
}

// Onto a LiDAR grid (no clear): the camera's table top counts, and its free space does not undo
// the LiDAR's leg.
TEST(DepthViews, OverALidarGridOccupiedWinsAndFreeDoesNotUndoIt) {
  LocalOccupancy g(LocalOccupancyParams{128, 0.01});  // all free
  g.set(g.pixel_of({0.0, 0.1}).x(), g.pixel_of({0.0, 0.1}).y(), 0.0f);  // a leg at 0.1 m on the left
  const DepthRays ahead = rays_at(0.0, 0.3, 0.3), left = rays_at(std::numbers::pi / 2, 0.5, INFINITY);
  const std::vector<PlacedDepthView> views = {{&ahead, 0.0}, {&left, 0.0}};
  draw_depth_views(views, 1.0, false, g);
  EXPECT_EQ(at(g, 0.4, 0.0), 0.0f) << "the table top";
  EXPECT_EQ(at(g, 0.0, 0.1), 0.0f) << "the leg";
  EXPECT_EQ(at(g, -0.3, 0.0), 1.0f) << "the LiDAR's free space where the camera did not look";
}

TEST(DepthViews, RefusesANullViewANonFiniteYawAndABadStretch) {
  LocalOccupancy g(LocalOccupancyParams{32, 0.01});
  const DepthRays r = rays_at(0.0, 0.1, 0.1);
  const PlacedDepthView null_view{nullptr, 0.0}, nan_yaw{&r, NAN}, ok{&r, 0.0};
  EXPECT_NE(what([&] { draw_depth_views({&null_view, 1}, 1.0, true, g); }).find("view 0 has no rays"), std::string::npos);
  EXPECT_NE(what([&] { draw_depth_views({&nan_yaw, 1}, 1.0, true, g); }).find("not finite"), std::string::npos);
  EXPECT_NE(what([&] { draw_depth_views({&ok, 1}, 0.0, true, g); }).find("stretch"), std::string::npos);
}

TEST(DepthOccupancy, BuildAllocatesNothing) {
  const DepthOccupancyParams p = level_camera();
  const auto frame = render_depth({{0.5, 0.6, -3.0, 3.0, 0.0, 2.0}}, p.intrinsics, p.mount, kW, kH);
  DepthOccupancy occ(p, kW, kH);
  LocalOccupancy grid;
  const std::size_t before = testing::g_allocations_on_this_thread;
  for (int k = 0; k < 3; ++k) occ.build(frame.view(), grid);
  EXPECT_EQ(testing::g_allocations_on_this_thread, before);
}

}  // namespace
}  // namespace cmn
