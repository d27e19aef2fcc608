#pragma once
// `cmnctl status` for people: a few aligned lines from the status object of a reply. Tolerates
// missing or null fields (an older or newer cmnd), showing "-" for them.

#include <string>

#include <nlohmann/json.hpp>

namespace cmn::ctl {

std::string format_status(const nlohmann::json& status);

}  // namespace cmn::ctl
