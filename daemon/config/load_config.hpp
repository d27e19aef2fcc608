#pragma once
// Loading cmnd's YAML config against the schema (daemon/config/schema.hpp, docs/config.md).
// Configure-time only: it reads files, allocates and throws.
//
// Every error is a ConfigError naming the file, the key and the reason: an unreadable file, bad
// YAML (with its line and column), an unknown key (with "did you mean" when one is close), a
// key given twice, a wrong type, a value out of range, a missing required key, a path that does
// not exist, and combinations that cannot work (min above max, sub-cells with a 7-cell patch).
// Keys not in the file keep their defaults.

#include <filesystem>
#include <string_view>

#include "daemon/config/config_error.hpp"
#include "daemon/config/daemon_config.hpp"
#include "daemon/continuous_navigator.hpp"
#include "estimators/depth_occupancy.hpp"
#include "estimators/observation.hpp"

namespace cmn {

DaemonConfig load_config(const std::filesystem::path& file);

// The same for text already read: `file` names it in messages, and relative paths in it resolve
// against file's folder.
DaemonConfig parse_config(std::string_view yaml_text, const std::filesystem::path& file);

// The navigation parameters for this map: when the scale is estimated and the config gives no
// hint, the map's own nominal cell size (metadata, e.g. a scale learned on an earlier run and
// written back with `cmn-map set-scale`) becomes the prior, searched over
// [size / map.scale_hint_spread, size x map.scale_hint_spread]. Otherwise cfg.navigation as is.
// `why` (if given) is set to a line saying which prior was used.
NavigatorParams navigation_for_map(const DaemonConfig& cfg, const CoarseMap& map, std::string* why = nullptr);

// The continuous navigator's parameters (navigation.continuous.*), its scale prior the one
// `navigation` (navigation_for_map's result) settled on.
ContinuousNavigatorParams continuous_for(const DaemonConfig& cfg, const NavigatorParams& navigation);
// perception.mode as the worker takes it, and the depth band (heights, depths; the decimation of
// the RealSense's frames, 1 for the simulated camera's, which come decimated).
Perception perception_for(const DaemonConfig& cfg);
DepthOccupancyParams depth_band_for(const DaemonConfig& cfg);

}  // namespace cmn
