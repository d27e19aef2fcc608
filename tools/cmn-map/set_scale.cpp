// cmn-map set-scale: record a cell size in a .cmap's metadata, given or learned by cmnd (the
// `scale` of a `cmnctl status --json` reply), so that the next run's scale prior starts there
// (navigation_for_map in daemon/config/load_config.hpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "estimators/map_io/map_file.hpp"
#include "tools/cmn-map/commands.hpp"

namespace cmn::tools {
namespace {

// The geometric mean of the estimate's two axes, from a status reply; UsageError when the file
// is not one, or its scale was not estimated or is still spread over more than max_spread.
double learned_scale(const std::filesystem::path& file, double max_spread, std::string& detail) {
  std::ifstream in(file);
  if (!in) throw UsageError(file.string() + ": cannot read it");
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_discarded()) throw UsageError(file.string() + ": not JSON (expected `cmnctl status --json` output)");
  const nlohmann::json* s = &j;
  if (j.contains("status")) s = &j["status"];
  if (!s->is_object() || !s->contains("scale") || !(*s)["scale"].is_object())
    throw UsageError(file.string() + ": has no \"scale\" object (expected `cmnctl status --json` output)");
  const nlohmann::json& sc = (*s)["scale"];
  if (!sc.value("estimated", false))
    throw UsageError(file.string() + ": the scale was not estimated on that run (map.scale known): nothing learned");
  const auto pair = [&](const char* key) {
    const nlohmann::json& v = sc.value(key, nlohmann::json());
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
      throw UsageError(file.string() + ": scale." + key + " is not a pair of numbers");
    return std::array<double, 2>{v[0].get<double>(), v[1].get<double>()};
  };
  const std::array<double, 2> m = pair("m_per_cell"), spread = pair("log_spread");
  if (!(m[0] > 0.0 && m[1] > 0.0) || !std::isfinite(m[0]) || !std::isfinite(m[1]))
    throw UsageError(file.string() + ": scale.m_per_cell must be two positive numbers");
  const double relative = std::exp(std::max(spread[0], spread[1])) - 1.0;
  if (relative > max_spread) {
    char buf[160];
    std::snprintf(buf, sizeof buf, ": the estimate is still spread by +-%.0f%% (more than --max-spread %.0f%%): "
                  "let the robot localize first", 100 * relative, 100 * max_spread);
    throw UsageError(file.string() + buf);
  }
  char buf[160];
  std::snprintf(buf, sizeof buf, "learned %.3f x %.3f m per cell (+-%.0f%%)", m[0], m[1], 100 * relative);
  detail = buf;
  return std::sqrt(m[0] * m[1]);
}

}  // namespace

int run_set_scale(const SetScaleOptions& o) {
  CoarseMap map = load_coarse_map(o.map);
  std::string detail = "given";
  const double cell_m = o.cell_size_m ? *o.cell_size_m : learned_scale(o.from_status, o.max_spread, detail);
  map.metadata().nominal_cell_size_m = cell_m;
  const std::filesystem::path out = o.out.empty() ? o.map : o.out;
  save_coarse_map(map, out);
  std::printf("cmn-map: wrote %s: nominal cell size %.3f m (%s)\n", out.string().c_str(), cell_m, detail.c_str());
  return 0;
}

}  // namespace cmn::tools
