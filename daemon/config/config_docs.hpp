#pragma once
// The config reference, generated from the schema so that it cannot drift from the code:
// docs/config.md is this text (tests/daemon/config_docs_test.cpp compares them).

#include <string>

namespace cmn {

// Markdown: a short preamble and one table row per key (key, type, unit, default, range,
// description), defaults read from a default-constructed DaemonConfig.
std::string config_reference_markdown();

}  // namespace cmn
