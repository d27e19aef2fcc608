#pragma once
// A planar LiDAR scan in the robot frame: angle 0 = straight ahead (+x), counter-clockwise
// positive; a range of 0, NaN, inf or outside [range_min_m, range_max_m] means no return.

#include <vector>

namespace cmn {

struct Scan {
  double stamp_s = 0.0;
  float range_min_m = 0.05f;
  float range_max_m = 12.0f;
  std::vector<float> angles_rad;
  std::vector<float> ranges_m;  // same length as angles_rad

  std::size_t size() const { return ranges_m.size(); }
};

}  // namespace cmn
