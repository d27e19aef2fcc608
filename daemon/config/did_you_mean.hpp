#pragma once
// The known name closest to a misspelt one, for "unknown key (did you mean ...?)".

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace cmn {

// Edit distance (insert, delete, substitute one character) between a and b.
std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest to `name` when it is near enough to be a typo: within 3 edits, or a
// quarter of the name's length for long names; or a candidate that is `name` plus a unit suffix
// ("control.rate" -> "control.rate_hz"). Ties go to the first candidate.
std::optional<std::string> closest_name(std::string_view name, std::span<const std::string> candidates);

}  // namespace cmn
