#pragma once
// A depth image of a world of boxes on a floor, for the depth-occupancy tests and benchmark: each
// pixel's ray (estimators/depth_camera.hpp's frames) is intersected with every box (the slab
// method) and the floor z = 0, and the nearest hit's optical depth becomes its Z16 value (mm,
// rounded; 0 beyond max_depth_m or when nothing is hit). Deliberately naive: it is the reference
// the image path is checked against, not a simulator.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "estimators/depth_camera.hpp"

namespace cmn::testing {

struct Box {
  double x0, x1, y0, y1, z0, z1;  // robot frame, metres (x forward, y left, z up)
};

struct DepthFrame {
  int width_px = 0, height_px = 0;
  std::vector<std::uint8_t> bytes;  // Z16 little-endian, stride 2 * width
  Z16View view() const { return {bytes.data(), width_px, height_px, 2 * static_cast<std::size_t>(width_px)}; }
};

// The D435's depth stream at 848 x 480 (one unit's calibration).
inline DepthIntrinsics d435_848x480() { return {424.2, 424.2, 423.4, 240.0}; }

inline DepthFrame render_depth(const std::vector<Box>& boxes, const DepthIntrinsics& in, const MountPose& mount,
                               int width_px, int height_px, double max_depth_m = 10.0, bool floor = true) {
  const auto rot = optical_to_robot_rotation(mount);
  DepthFrame f;
  f.width_px = width_px;
  f.height_px = height_px;
  f.bytes.assign(2 * static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px), 0);
  const std::array<double, 3> o{mount.x_m, mount.y_m, mount.z_m};
  for (int v = 0; v < height_px; ++v) {
    for (int u = 0; u < width_px; ++u) {
      const double xo = (u - in.ppx_px) / in.fx_px, yo = (v - in.ppy_px) / in.fy_px;
      // Per metre of optical depth: t below is the optical depth itself.
      const std::array<double, 3> d{rot[0] * xo + rot[1] * yo + rot[2], rot[3] * xo + rot[4] * yo + rot[5],
                                    rot[6] * xo + rot[7] * yo + rot[8]};
      double best = std::numeric_limits<double>::infinity();
      if (floor && d[2] < 0.0) best = -o[2] / d[2];
      for (const Box& b : boxes) {
        double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
        const std::array<double, 3> lo{b.x0, b.y0, b.z0}, hi{b.x1, b.y1, b.z1};
        bool miss = false;
        for (int k = 0; k < 3 && !miss; ++k) {
          const auto ks = static_cast<std::size_t>(k);
          if (std::abs(d[ks]) < 1e-12) {
            miss = o[ks] < lo[ks] || o[ks] > hi[ks];
            continue;
          }
          double a = (lo[ks] - o[ks]) / d[ks], c = (hi[ks] - o[ks]) / d[ks];
          if (a > c) std::swap(a, c);
          t0 = std::max(t0, a);
          t1 = std::min(t1, c);
          miss = t0 > t1;
        }
        if (!miss && t0 > 0.0) best = std::min(best, t0);
      }
      if (!(best <= max_depth_m)) continue;
      const auto mm = static_cast<std::uint16_t>(std::clamp(std::lround(best * 1000.0), 0L, 65535L));
      const std::size_t i = 2 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(u));
      f.bytes[i] = static_cast<std::uint8_t>(mm & 0xff);
      f.bytes[i + 1] = static_cast<std::uint8_t>(mm >> 8);
    }
  }
  return f;
}

}  // namespace cmn::testing
