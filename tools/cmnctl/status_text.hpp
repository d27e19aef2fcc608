#pragma once
// `cmnctl status` for people: a few aligned lines from the status object of a reply, or one line
// of progress (what tools/run-demo prints per iteration). Tolerates missing or null fields (an
// older or newer cmnd), showing "-" for them.

#include <string>

#include <nlohmann/json.hpp>

namespace cmn::ctl {

std::string format_status(const nlohmann::json& status);

// "exploring  iteration   42  estimate (2, 3) E  confidence 0.81  last forward" (no newline).
std::string format_status_line(const nlohmann::json& status);

// "(row, col)" of the simulator's true cell in a `metrics` reply body (its "sim_truth"), or
// "unknown" (a real robot, or an older cmnd).
std::string format_truth_cell(const nlohmann::json& metrics);

}  // namespace cmn::ctl
