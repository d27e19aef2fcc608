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

namespace cmn {

DaemonConfig load_config(const std::filesystem::path& file);

// The same for text already read: `file` names it in messages, and relative paths in it resolve
// against file's folder.
DaemonConfig parse_config(std::string_view yaml_text, const std::filesystem::path& file);

}  // namespace cmn
