#pragma once
// Scans of small test worlds, for the obstacle stop's tests: a room (walls 3 m away unless a
// test says otherwise) with round posts in it, seen from a robot pose. Ranges are exact (no
// noise), so a test can say which beams must hit what.

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <vector>

#include "hal/types.hpp"

namespace cmn::testing {

// A round post, or a person seen from above, in the frame the scan is taken in (x ahead, y left).
struct Disc {
  double x_m = 0.0, y_m = 0.0, radius_m = 0.01;
};

// Range to the line x cos(n) + y sin(n) = d (a wall with normal n at distance d), inf if behind.
inline double wall_range(double angle, double normal_rad, double d) {
  const double c = std::cos(angle - normal_rad);
  return c > 1e-9 ? d / c : std::numeric_limits<double>::infinity();
}

// Range along `angle` from the origin to the disc's near surface, inf when the ray misses it.
inline double disc_range(double angle, const Disc& d) {
  const double ux = std::cos(angle), uy = std::sin(angle);
  const double along = d.x_m * ux + d.y_m * uy;
  const double off2 = d.x_m * d.x_m + d.y_m * d.y_m - along * along;
  const double r2 = d.radius_m * d.radius_m;
  if (along <= 0.0 || off2 > r2) return std::numeric_limits<double>::infinity();
  return along - std::sqrt(r2 - off2);
}

inline double open_room(double angle) {
  double r = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) r = std::min(r, wall_range(angle, k * std::numbers::pi / 2, 3.0));
  return r;
}

// `beams` beams equally spaced over 360 degrees from angle 0; stamp 1.
inline std::unique_ptr<hal::ScanSample> room_scan(int beams, const std::vector<Disc>& discs,
                                                  const std::function<double(double)>& walls = open_room) {
  auto s = std::make_unique<hal::ScanSample>();
  s->stamp_ns = 1;
  s->beams = static_cast<std::uint32_t>(beams);
  for (int i = 0; i < beams; ++i) {
    const double a = std::remainder(2.0 * std::numbers::pi * i / beams, 2.0 * std::numbers::pi);
    double r = walls(a);
    for (const Disc& d : discs) r = std::min(r, disc_range(a, d));
    s->angles_rad[static_cast<std::size_t>(i)] = static_cast<float>(a);
    s->ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(r);
  }
  return s;
}

}  // namespace cmn::testing
