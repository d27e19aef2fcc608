#pragma once
// A picture of one trial over time: for a few moments, the world with the robot's true track,
// the coarse map with the estimate, the planned path and the goal, and the belief of each heading
// layer as a heat map.

#include <filesystem>
#include <vector>

#include "tools/cmn-sim/trial.hpp"

namespace cmn::sim {

// Throws MapIoError when the PNG cannot be written.
void write_render(const std::filesystem::path& png, const Scenario& sc, const TrialResult& result,
                  const std::vector<TrialFrame>& frames, int moments = 5);

}  // namespace cmn::sim
