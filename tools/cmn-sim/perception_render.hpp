#pragma once
// A picture of what the robot's sensors make of one pose (issue 13): the LiDAR's local occupancy,
// the depth camera's four-view pivot panorama (hal/sim/depth_camera_sim.hpp, fused with the
// corner fill) and the two fused, side by side. White free, black occupied, grey unknown; the
// robot at each grid's centre facing right.

#include <cstdint>
#include <filesystem>

#include "tools/cmn-sim/trial.hpp"

namespace cmn::sim {

// At trial `seed`'s start pose. Throws MapIoError when the PNG cannot be written.
void write_perception_render(const std::filesystem::path& png, const Scenario& sc, std::uint64_t seed);

}  // namespace cmn::sim
