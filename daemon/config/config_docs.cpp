#include "daemon/config/config_docs.hpp"

#include <sstream>

#include "daemon/config/schema.hpp"

namespace cmn {

namespace {

// A table cell: '|' would end the cell.
std::string cell(std::string_view text) {
  std::string out;
  for (char ch : text) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

}  // namespace

std::string config_reference_markdown() {
  std::ostringstream md;
  md << "# cmnd configuration reference\n\n"
        "<!-- Generated from daemon/config/schema.cpp by config_reference_markdown(); do not edit.\n"
        "     Regenerate: CMN_WRITE_CONFIG_DOC=1 build/bin/cmn_tests --gtest_filter='ConfigDocs.*' -->\n\n"
        "`cmnd --config FILE` reads one YAML file; `configs/sim.yaml` is the default (installed as\n"
        "`/etc/cmn/cmnd.yaml`). Keys are dotted paths into nested mappings: `control.rate_hz: 100` is\n\n"
        "```yaml\ncontrol:\n  rate_hz: 100\n```\n\n"
        "A key that is not in the file keeps its default. An unknown key, a value of the wrong type or\n"
        "out of range, a missing required key or a path that does not exist stops cmnd at start-up with\n"
        "one line naming the file, the key and the reason (exit code 2). Relative paths are relative to\n"
        "the config file's folder. Ranges: `[a, b]` includes both ends, `(a, b]` excludes a.\n"
        "Angles a person sets by eye are in degrees (`_deg`), like cmn-sim's options; the code holds\n"
        "radians.\n\n"
        "The defaults of `navigation.*` are the navigator's (`daemon/navigator.hpp`, measured with\n"
        "cmn-sim, docs/accuracy.md); the local grid always spans `navigation.filter.patch_cells` cells of\n"
        "`navigation.assumed_cell_m`, and `map.cell_size_hint_m`, when given, sets both the step and the\n"
        "assumed cell. `robot.radius_m` is used by both the navigator and the simulated robot.\n\n"
        "| key | type | unit | default | range | description |\n"
        "|---|---|---|---|---|---|\n";
  DaemonConfig defaults;
  for (const KeySpec& k : config_schema()) {
    const std::string value = k.required ? "required" : value_text(k, defaults);
    md << "| `" << k.key << "` | " << cell(type_name(k)) << " | " << cell(k.unit) << " | " << cell(value)
       << " | " << (k.range ? range_text(*k.range) : "") << " | " << cell(k.description) << " |\n";
  }
  return md.str();
}

}  // namespace cmn
