#include "hal/sim/depth_camera_sim.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimators/depth_occupancy.hpp"
#include "estimators/occupancy_fusion.hpp"
#include "estimators/scan_occupancy.hpp"
#include "tests/support/walled_room.hpp"

namespace cmn {
namespace {

// A 4 x 3 m room with a 0.5 m square blob at x 2.0-2.5, y 1.25-1.75 that the LiDAR does not see
// (a table top, SimParams::invisible_fraction); the walls' ring is too large to be hidden.
WorldSim room_with_table() {
  WorldMap w = cmn::testing::walled_room(4.0, 3.0);
  for (int row = 0; row < w.height; ++row)
    for (int col = 0; col < w.width; ++col) {
      const Eigen::Vector2d p = w.world_of({col + 0.5, row + 0.5});
      if (p.x() > 2.0 && p.x() < 2.5 && p.y() > 1.25 && p.y() < 1.75) {
        w.cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(w.width) + static_cast<std::size_t>(col)] = Cell::kOccupied;
      }
    }
  SimParams sp;
  sp.invisible_fraction = 1.0;
  sp.invisible_max_area_m2 = 0.3;
  sp.lidar.range_noise_sigma_m = 0.0;
  return WorldSim(w, sp, 1);
}

SimDepthCameraParams quarter_res() {  // 212 x 120, as the D435's 848 x 480 decimated by 4
  SimDepthCameraParams p;
  p.width_px = 212;
  p.height_px = 120;
  p.intrinsics = {106.05, 106.05, 105.85, 60.0};
  p.noise = false;
  return p;
}

double depth_at(const Z16View& v, int u, int row) { return v.at(u, row) * 0.001; }

TEST(SimDepthCamera, SeesTheFarWallUnderTheTableAndTheTableTopAtItsHeight) {
  const WorldSim world = room_with_table();
  ASSERT_EQ(world.obstacle_at(2.25, 1.5), WorldSim::Obstacle::kHidden);
  ASSERT_EQ(world.obstacle_at(4.02, 1.5), WorldSim::Obstacle::kVisible);
  ASSERT_EQ(world.obstacle_at(1.0, 1.5), WorldSim::Obstacle::kNone);
  SimDepthCamera cam(world, quarter_res(), 1);
  std::vector<std::uint8_t> buf;
  const Z16View v = cam.render(Pose2(1.0, 1.5, 0.0), buf);
  // Straight on at 0.3 m the ray passes under the top: the far wall, 3 m along the axis.
  EXPECT_NEAR(depth_at(v, 106, 60), 3.0, 0.005);
  // 23 degrees up (row 60 - 106 * 0.425 = 15) it meets the top's front edge, 1 m ahead.
  EXPECT_NEAR(depth_at(v, 106, 15), 1.0, 0.005);
  // Looking down it meets the floor: row 110 is 25 degrees down, the floor 0.64 m ahead.
  EXPECT_NEAR(depth_at(v, 106, 110), 0.3 / (50.0 / 106.05), 0.005);
}

// The level camera's one march per column sees what the per-pixel march sees (a pitch of a
// micro-radian takes the per-pixel path: a few micrometres at 3 m): every pixel within 2 mm but at
// the scene's edges, where the two bisect to different sides.
TEST(SimDepthCamera, TheColumnMarchSeesWhatThePixelMarchSees) {
  const WorldSim world = room_with_table();
  SimDepthCameraParams level = quarter_res(), tilted = quarter_res();
  tilted.mount.pitch_rad = 1e-6;
  SimDepthCamera a(world, level, 1), b(world, tilted, 1);
  std::vector<std::uint8_t> ba, bb;
  for (const Pose2& pose : {Pose2(1.0, 1.5, 0.0), Pose2(0.5, 0.5, 0.7), Pose2(3.0, 2.5, -2.0)}) {
    const Z16View va = a.render(pose, ba), vb = b.render(pose, bb);
    int differ = 0, seen = 0;
    for (int v = 0; v < va.height_px; ++v)
      for (int u = 0; u < va.width_px; ++u) {
        seen += va.at(u, v) > 0 ? 1 : 0;
        differ += std::abs(static_cast<int>(va.at(u, v)) - static_cast<int>(vb.at(u, v))) > 2 ? 1 : 0;
      }
    EXPECT_GT(seen, va.width_px * va.height_px / 2);
    EXPECT_LT(differ, va.width_px * va.height_px / 200) << "at " << pose.x() << ", " << pose.y();
  }
}

// A decimated frame is the native one's every 4th ray: the same scene at a quarter of the size.
TEST(SimDepthCamera, ADecimatedFrameSeesTheNativeScene) {
  const WorldSim world = room_with_table();
  SimDepthCameraParams native;
  native.noise = false;
  SimDepthCameraParams dec = native;
  dec.decimation = 4;
  SimDepthCamera a(world, native, 1), b(world, dec, 1);
  EXPECT_EQ(b.out_width_px(), 212);
  EXPECT_EQ(b.out_height_px(), 120);
  std::vector<std::uint8_t> ba, bb;
  const Z16View va = a.render(Pose2(1.0, 1.5, 0.0), ba), vb = b.render(Pose2(1.0, 1.5, 0.0), bb);
  ASSERT_EQ(vb.width_px, 212);
  // Output pixel (u, v) is the ray of native pixel (4 u + 1.5, 4 v + 1.5): between natives 4u+1 and 4u+2.
  for (const auto& [u, v] : {std::pair{53, 30}, std::pair{26, 3}, std::pair{26, 110}, std::pair{150, 60}}) {
    const double d = vb.at(u, v), n1 = va.at(4 * u + 1, 4 * v + 1), n2 = va.at(4 * u + 2, 4 * v + 2);
    EXPECT_GE(d, std::min(n1, n2) - 3) << u << ", " << v;
    EXPECT_LE(d, std::max(n1, n2) + 3) << u << ", " << v;
  }
}

// What the issue is for: the table is free to the LiDAR and occupied to the camera, and the
// fused grid has it.
TEST(SimDepthCamera, TheTableTheLidarMissesIsOccupiedInTheDepthGridAndTheFusedOne) {
  WorldSim world = room_with_table();
  world.set_pose(Pose2(1.0, 1.5, 0.0));
  Scan scan;
  world.scan(scan);
  LocalOccupancy lidar({256, 0.01}), depth({256, 0.01}), fused({256, 0.01});
  scan_to_local_occupancy(scan, ScanOccupancyParams{}, lidar);
  const SimDepthCameraParams cp = quarter_res();
  SimDepthCamera cam(world, cp, 1);
  std::vector<std::uint8_t> buf;
  DepthOccupancyParams dp;
  dp.intrinsics = cp.intrinsics;
  dp.mount = cp.mount;
  DepthOccupancy occ(dp, cp.width_px, cp.height_px);
  occ.build(cam.render(world.pose(), buf), depth);
  fuse_same_frame(lidar, depth, fused);
  const Eigen::Vector2i table = lidar.pixel_of({1.1, 0.0});
  EXPECT_EQ(lidar.at(table.x(), table.y()), 1.0f) << "the LiDAR's plane passes under the top";
  EXPECT_EQ(depth.at(table.x(), table.y()), 0.0f);
  EXPECT_EQ(fused.at(table.x(), table.y()), 0.0f);
  const Eigen::Vector2i before = lidar.pixel_of({0.6, 0.0});
  EXPECT_EQ(fused.at(before.x(), before.y()), 1.0f);
}

TEST(SimDepthCamera, NoiseGrowsWithTheSquareOfTheDepthAsTheD435s) {
  const WorldSim world = room_with_table();
  SimDepthCameraParams p;  // full 848 x 480, noise on
  SimDepthCamera cam(world, p, 7);
  std::vector<std::uint8_t> buf;
  // 2 m from the east wall, facing it, 0.5 m from the south wall: a flat wall at Z = 2 m.
  const Z16View v = cam.render(Pose2(2.0, 0.5, 0.0), buf);
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int row = 230; row <= 250; ++row)
    for (int u = 424 - 70; u <= 424 + 70; ++u) {
      const double z = depth_at(v, u, row);
      ASSERT_GT(z, 0.0);
      sum += z;
      sum2 += z * z;
      ++n;
    }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  const double expected = 2.0 * 2.0 * 0.08 / (424.2 * 0.05);  // 15.1 mm
  EXPECT_NEAR(mean, 2.0, 0.003);
  EXPECT_NEAR(sd, expected, 0.15 * expected);
}

TEST(SimDepthCamera, NearerThanMinZAndHolesReadZero) {
  const WorldSim world = room_with_table();
  std::vector<std::uint8_t> buf;
  // Quarter resolution: MinZ = 106.05 * 0.05 / 126 = 4 cm; at full resolution 17 cm.
  SimDepthCameraParams full = quarter_res();
  full.width_px = 848;
  full.height_px = 480;
  full.intrinsics = {424.2, 424.2, 423.4, 240.0};
  SimDepthCamera cam(world, full, 1);
  const Z16View v = cam.render(Pose2(3.9, 1.5, 0.0), buf);  // 0.1 m from the east wall
  int nonzero = 0;
  for (int row = 0; row < 480; ++row)
    for (int u = 0; u < 848; ++u) nonzero += v.at(u, row) != 0 ? 1 : 0;
  EXPECT_EQ(nonzero, 0);
  SimDepthCameraParams holes = quarter_res();
  holes.hole_probability = 0.3;
  SimDepthCamera holey(world, holes, 3);
  const Z16View hv = holey.render(Pose2(1.0, 1.5, 0.0), buf);
  int zero = 0;
  for (int row = 0; row < 120; ++row)
    for (int u = 0; u < 212; ++u) zero += hv.at(u, row) == 0 ? 1 : 0;
  EXPECT_NEAR(zero / (212.0 * 120.0), 0.3, 0.03);
}

TEST(SimDepthCamera, RefusesBadParams) {
  const WorldSim world = room_with_table();
  auto message = [&](auto change) {
    SimDepthCameraParams p = quarter_res();
    change(p);
    try {
      SimDepthCamera cam(world, p, 1);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message([](auto& p) { p.intrinsics.fx_px = -1.0; }).find("intrinsics"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.width_px = 0; }).find("image size"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.mount.z_m = 3.0; }).find("mount.z_m"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.table_top_m = 0.5; }).find("table"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.hole_probability = 2.0; }).find("hole_probability"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.decimation = 0; }).find("decimation"), std::string::npos);
  EXPECT_NE(message([](auto& p) { p.decimation = 9; }).find("decimation"), std::string::npos);
  EXPECT_EQ(message([](auto&) {}), "accepted");
}

}  // namespace
}  // namespace cmn

namespace cmn {
namespace {

// The colour stream of the same view (perception.mode rgb): what each pixel's ray met, in flat
// colours, darker further off; the pixels that read the table top in depth are the table's brown.
TEST(SimDepthCamera, TheColourImageShowsTheFloorTheWallsAndTheTableTop) {
  const WorldSim world = room_with_table();
  SimDepthCamera cam(world, quarter_res(), 1);
  std::vector<std::uint8_t> rgb;
  cam.render_rgb(Pose2(1.0, 1.5, 0.0), rgb);
  ASSERT_EQ(rgb.size(), 3u * 212u * 120u);
  const auto px = [&](int u, int row) {
    const std::size_t i = 3 * (static_cast<std::size_t>(row) * 212 + static_cast<std::size_t>(u));
    return std::array<int, 3>{rgb[i], rgb[i + 1], rgb[i + 2]};
  };
  const std::array<int, 3> table = px(106, 15), wall = px(106, 60), floor = px(106, 110);
  // The table top (1 m) is red over blue, the wall (3 m) grey-beige, the floor (0.64 m) grey.
  EXPECT_GT(table[0], table[2] + 40) << table[0] << " " << table[2];
  EXPECT_LT(std::abs(wall[0] - wall[2]), 40);
  EXPECT_LT(std::abs(floor[0] - floor[2]), 40);
  // Shading: the wall 3 m off is darker than the same colour would be near.
  EXPECT_LT(wall[0], 205 * 0.75);
  // Rendering colour draws nothing from the noise stream: the depth frames stay the same.
  SimDepthCameraParams noisy = quarter_res();
  noisy.noise = true;
  SimDepthCamera a(world, noisy, 9), b(world, noisy, 9);
  std::vector<std::uint8_t> za, zb;
  (void)a.render(Pose2(1.0, 1.5, 0.0), za);
  b.render_rgb(Pose2(1.0, 1.5, 0.0), rgb);
  (void)b.render(Pose2(1.0, 1.5, 0.0), zb);
  EXPECT_EQ(za, zb);
}

}  // namespace
}  // namespace cmn
