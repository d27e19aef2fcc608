#pragma once
// One trial step by step as CSV, for when a picture is not enough: what the robot believed, what
// it did, and where it really was.

#include <filesystem>
#include <vector>

#include "tools/cmn-sim/trial.hpp"

namespace cmn::sim {

// Columns: step, true_row, true_col, true_heading, mode, action, est_row, est_col, est_heading,
// confidence, measured, wall_ahead, truth_area_mass (the belief within one cell of the true
// cell), rival_row, rival_col, rival_heading, rival_mass (the most probable state more than one
// cell from the estimate). A continuous trial's frames get their own columns instead: the truth
// and the estimate in map cells and degrees, their errors, the filter's confidence, cluster
// masses, particle count, injected particles, the scan's log evidence and Augmented MCL's
// short- and long-term averages of the log evidence, the scale and the twist. Throws MapIoError when the file cannot be written.
void write_trace(const std::filesystem::path& csv, const Scenario& sc, const std::vector<TrialFrame>& frames);

}  // namespace cmn::sim
