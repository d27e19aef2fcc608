#include "daemon/status/snapshot.hpp"

#include <cmath>

namespace cmn::status {

namespace {

using nlohmann::json;

// JSON has no NaN or infinity; a broken number shows as null instead of breaking the reply.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json cell_json(CellIndex c) { return {{"row", c.row}, {"col", c.col}}; }

json pose_json(const CellPose& p) {
  return {{"row", p.cell.row}, {"col", p.cell.col}, {"heading", heading_name(p.heading)}};
}

json hypotheses_json(const std::vector<RankedHypothesis>& hs) {
  json out = json::array();
  for (const RankedHypothesis& h : hs) {
    json j = pose_json(h.pose);
    j["mass"] = number(h.mass);
    out.push_back(std::move(j));
  }
  return out;
}

json path_json(const std::vector<CellIndex>& path) {
  json out = json::array();
  for (const CellIndex& c : path) out.push_back(json::array({c.row, c.col}));
  return out;
}

json loop_json(const LoopTiming& t) {
  return {{"iterations", t.iterations},
          {"overruns", t.overruns},
          {"skipped", t.skipped},
          {"wake_latency_p50_us", number(t.wake_latency_p50_us)},
          {"wake_latency_p99_us", number(t.wake_latency_p99_us)},
          {"wake_latency_p999_us", number(t.wake_latency_p999_us)},
          {"wake_latency_max_us", number(t.wake_latency_max_us)},
          {"period_s", number(t.period_s)}};
}

char cell_char(Cell c) { return c == Cell::kFree ? '.' : c == Cell::kOccupied ? '#' : '?'; }

json map_cells_json(const CoarseMap& map) {
  json rows = json::array();
  for (int r = 0; r < map.rows(); ++r) {
    std::string line(static_cast<std::size_t>(map.cols()), '.');
    for (int c = 0; c < map.cols(); ++c) line[static_cast<std::size_t>(c)] = cell_char(map.at({r, c}));
    rows.push_back(std::move(line));
  }
  return rows;
}

json map_json(const CoarseMap* map, bool include_cells) {
  if (map == nullptr) return nullptr;
  json j = {{"rows", map->rows()}, {"cols", map->cols()}};
  if (include_cells) j["cells"] = map_cells_json(*map);
  return j;
}

json belief_json(const std::vector<std::vector<double>>& layers) {
  json out = json::array();
  for (const auto& layer : layers) {
    json l = json::array();
    for (const double p : layer) l.push_back(number(p));
    out.push_back(std::move(l));
  }
  return out;
}

}  // namespace

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::kIdle: return "idle";
    case Mode::kExploring: return "exploring";
    case Mode::kPlanning: return "planning";
    case Mode::kArrived: return "arrived";
    case Mode::kUnreachable: return "unreachable";
    case Mode::kPaused: return "paused";
    case Mode::kStopped: return "stopped";
    case Mode::kAmbiguous: return "ambiguous";
  }
  return "unknown";
}

json to_json(const StatusSnapshot& s, bool include_belief) {
  json j;
  j["mode"] = mode_name(s.mode);
  j["estimate"] = pose_json(s.estimate);
  j["confidence"] = number(s.confidence);
  j["hypotheses"] = hypotheses_json(s.hypotheses);
  j["entropy_nats"] = number(s.entropy_nats);
  j["scale"] = {{"estimated", s.scale.estimated},
                {"m_per_cell", {number(s.scale.x_m_per_cell), number(s.scale.y_m_per_cell)}},
                {"log_spread", {number(s.scale.x_log_spread), number(s.scale.y_log_spread)}},
                {"layers", s.scale.layers},
                {"active_layers", s.scale.active_layers}};
  if (s.pose) {
    const StatusSnapshot::ContinuousPose& p = *s.pose;
    j["pose"] = {{"x_cells", number(p.x_cells)},
                 {"y_cells", number(p.y_cells)},
                 {"yaw_rad", number(p.yaw_rad)},
                 {"covariance_cells2", {number(p.cov_xx), number(p.cov_xy), number(p.cov_yy)}},
                 {"yaw_std_rad", number(p.yaw_std_rad)},
                 {"particles", p.particles},
                 {"rival_mass", number(p.rival_mass)}};
  }
  j["perception"] = {{"mode", s.perception.mode},
                     {"using", s.perception.using_now},
                     {"views", s.perception.views},
                     {"occupied_share", s.perception.occupied_share},
                     {"processing_s", number(s.perception.processing_s)},
                     {"note", s.perception.note}};
  j["goal"] = s.goal ? cell_json(*s.goal) : json(nullptr);
  j["path"] = path_json(s.path);
  j["last_command"] = {{"name", s.last_command.name}, {"result", s.last_command.result}};
  j["controller"] = {{"active", s.controller.active},
                     {"target", s.controller.target},
                     {"remaining", number(s.controller.remaining)},
                     {"remaining_unit", s.controller.remaining_unit}};
  j["obstacle"] = {{"verdict", s.obstacle.verdict},
                   {"nearest_m", number(s.obstacle.nearest_m)},
                   {"reach_m", number(s.obstacle.reach_m)},
                   {"blocked", s.obstacle.blocked},
                   {"scan_age_s", number(s.obstacle.scan_age_s)}};
  j["devices"] = s.devices;
  j["faults"] = {{"latched", s.faults.latched}, {"active", s.faults.active}};
  j["loop"] = loop_json(s.loop);
  j["iteration"] = s.iteration;
  j["map"] = map_json(s.map.get(), include_belief);
  if (include_belief) j["belief"] = belief_json(s.belief);
  return j;
}

}  // namespace cmn::status
