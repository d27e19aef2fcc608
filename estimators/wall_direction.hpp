#pragma once
// Dominant wall direction from one scan. The robot may start at any yaw, but CMN's filter only
// knows the four cardinal yaws; indoor walls mostly meet at right angles, so before the first
// iteration the robot turns until its axes run along the walls, leaving only the 4-way ambiguity
// that the filter's yaw layers resolve.
//
// Method: every return gets a local line direction from the points within window_radius_m of it
// (a principal-axis fit) and a weight = the wall length it stands for (half the gaps to its
// neighbours) x how line-like its neighbourhood is. Directions are folded modulo 90 degrees by
// averaging them at four times their angle on the unit circle; then a second pass averages only
// the directions close to that first estimate, so corners and clutter do not drag it.

#include <numbers>
#include <optional>

#include "estimators/scan.hpp"

namespace cmn {

struct WallDirectionParams {
  // Radius of the neighbourhood a return's local line is fitted to, metres (> 0). Wider averages
  // out range noise; narrower keeps short walls and corners apart.
  double window_radius_m = 0.25;
  // Fewest returns (the point itself included) for a local fit (>= 3).
  int min_window_points = 4;
  // "Clear structure": the concentration |sum w e^(4i theta)| / sum w of all local directions must
  // reach this (0..1). 1 = every local direction agrees modulo 90 degrees, 0 = no preferred
  // direction. Measured on 360-beam scans with 2 cm noise and 10% dropped beams: rectangular
  // rooms 0.84..0.99, circular rooms (robot anywhere inside) at most 0.13.
  double min_concentration = 0.5;
  // And the weighted wall length behind the estimate must reach this, metres (>= 0), so that a
  // handful of returns cannot decide.
  double min_support_m = 1.0;
  // The second pass keeps local directions within this of the first estimate (modulo 90 deg).
  double inlier_half_width_rad = 10.0 * std::numbers::pi / 180.0;
};

// The direction of the dominant walls in the robot frame (x forward, counter-clockwise), modulo
// 90 degrees, in [-pi/4, pi/4); std::nullopt without clear structure (see WallDirectionParams).
// Turning the robot counter-clockwise by the result lines its forward axis up with a wall.
// Invalid returns (scan.hpp) are skipped; the beams are taken in scan order, so neighbours in the
// array should be neighbours in angle, as a LiDAR delivers them. Allocates a scratch array of the
// scan's size: worker-thread code, not for the control loop.
std::optional<double> dominant_wall_direction_rad(const Scan& scan,
                                                  const WallDirectionParams& params = {});

}  // namespace cmn
