#include "tools/cmn-sim/perception_render.hpp"

#include <array>
#include <cstdio>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "estimators/depth_occupancy.hpp"
#include "estimators/map_io/photo.hpp"
#include "estimators/occupancy_fusion.hpp"
#include "estimators/scan_occupancy.hpp"
#include "hal/sim/depth_camera_sim.hpp"
#include "hal/sim/world_sim.hpp"

namespace cmn::sim {
namespace {

constexpr int kPanelPx = 300;

cv::Mat draw_grid(const LocalOccupancy& g, const char* title) {
  const int n = g.size_px();
  cv::Mat small(n, n, CV_8UC3);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const float v = g.at(r, c);
      const auto grey = static_cast<unsigned char>(v == 0.0f ? 0 : v == 1.0f ? 255 : 170);
      small.at<cv::Vec3b>(r, c) = {grey, grey, grey};
    }
  cv::Mat big;
  cv::resize(small, big, {kPanelPx, kPanelPx}, 0, 0, cv::INTER_NEAREST);
  const cv::Point centre(kPanelPx / 2, kPanelPx / 2);
  cv::circle(big, centre, 5, cv::Scalar(40, 40, 220), cv::FILLED, cv::LINE_AA);
  cv::arrowedLine(big, centre, {centre.x + 22, centre.y}, cv::Scalar(40, 40, 220), 2, cv::LINE_AA, 0, 0.4);
  cv::rectangle(big, {0, 0}, {kPanelPx - 1, kPanelPx - 1}, cv::Scalar(120, 120, 120), 1);
  cv::Mat out;
  cv::copyMakeBorder(big, out, 26, 4, 4, 4, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  cv::putText(out, title, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
  return out;
}

}  // namespace

void write_perception_render(const std::filesystem::path& png, const Scenario& sc, std::uint64_t seed) {
  WorldSim world(sc.world, sc.sim, seed);
  const Pose2 pose = trial_start_pose(sc, seed);
  world.set_pose(pose);
  Scan scan;
  world.scan(scan);
  LocalOccupancy lidar(sc.nav.grid);
  scan_to_local_occupancy(scan, ScanOccupancyParams{}, lidar);

  const SimDepthCameraParams cp;  // a D435 at 848 x 480, level at 0.3 m, with its noise
  SimDepthCamera camera(world, cp, seed);
  DepthOccupancyParams dp;
  dp.intrinsics = cp.intrinsics;
  dp.mount = cp.mount;
  DepthOccupancy occupancy(dp, cp.width_px, cp.height_px);
  std::array<LocalOccupancy, 4> views{LocalOccupancy(sc.nav.grid), LocalOccupancy(sc.nav.grid),
                                      LocalOccupancy(sc.nav.grid), LocalOccupancy(sc.nav.grid)};
  std::array<const LocalOccupancy*, 4> view_ptrs{};
  std::array<double, 4> yaws{};
  std::vector<std::uint8_t> z16;
  for (std::size_t k = 0; k < 4; ++k) {
    yaws[k] = static_cast<double>(k) * std::numbers::pi / 2.0;  // the pivots, left quarter turns
    occupancy.build(camera.render(Pose2(pose.x(), pose.y(), pose.yaw_rad + yaws[k]), z16), views[k]);
    view_ptrs[k] = &views[k];
  }
  LocalOccupancy panorama(sc.nav.grid), fused(sc.nav.grid);
  fuse_views(view_ptrs, yaws, panorama);
  fill_corners(panorama);
  fuse_same_frame(lidar, panorama, fused);

  cv::Mat row;
  cv::hconcat(std::vector<cv::Mat>{draw_grid(lidar, "LiDAR"), draw_grid(panorama, "depth: 4 pivots + corner fill"),
                                   draw_grid(fused, "fused")},
              row);
  char legend[200];
  std::snprintf(legend, sizeof legend, "white free, black occupied, grey unknown; %.2f m across; trial seed %llu",
                lidar.side_m(), static_cast<unsigned long long>(seed));
  cv::copyMakeBorder(row, row, 0, 26, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  cv::putText(row, legend, {6, row.rows - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
  write_png(png, from_mat(row));
}

}  // namespace cmn::sim
