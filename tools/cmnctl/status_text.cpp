#include "tools/cmnctl/status_text.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace cmn::ctl {

namespace {

using nlohmann::json;

const json& field(const json& j, const char* key) {
  static const json kNull;
  if (!j.is_object()) return kNull;
  const auto it = j.find(key);
  return it == j.end() ? kNull : *it;
}

std::string text(const json& j, const char* fallback = "-") {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_null()) return fallback;
  return j.dump();
}

std::string fixed(const json& j, int decimals) {
  if (!j.is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, j.get<double>());
  return buf;
}

std::string cell(const json& j) {
  if (!j.is_object()) return "-";
  return "(" + text(field(j, "row")) + ", " + text(field(j, "col")) + ")";
}

std::string pose(const json& j) { return j.is_object() ? cell(j) + " " + text(field(j, "heading")) : "-"; }

// An integer field as printf's %<width>d would show it, "-" when it is not an integer.
std::string integer(const json& j, int width) {
  char buf[32];
  if (!j.is_number_integer()) std::snprintf(buf, sizeof buf, "%*s", width, "-");
  else std::snprintf(buf, sizeof buf, "%*lld", width, static_cast<long long>(j.get<std::int64_t>()));
  return buf;
}

std::string padded(const std::string& s, std::size_t width) {
  return s.size() >= width ? s : s + std::string(width - s.size(), ' ');
}

void line(std::ostringstream& out, const char* label, const std::string& value) {
  char head[16];
  std::snprintf(head, sizeof head, "%-12s", label);
  out << head << value << "\n";
}

std::string mode_line(const json& s) { return text(field(s, "mode")) + "   (iteration " + text(field(s, "iteration")) + ")"; }

std::string estimate_line(const json& s) {
  return pose(field(s, "estimate")) + "   confidence " + fixed(field(s, "confidence"), 2) + "   entropy " +
         fixed(field(s, "entropy_nats"), 2) + " nats";
}

// "0.41 x 0.39 m per cell (+-6%, +-5%), 4 of 13 layers" or "0.40 m per cell (known)".
std::string scale_line(const json& s) {
  const json& sc = field(s, "scale");
  const json& m = field(sc, "m_per_cell");
  if (!m.is_array() || m.size() != 2) return "-";
  const bool estimated = field(sc, "estimated").is_boolean() && field(sc, "estimated").get<bool>();
  if (!estimated) return fixed(m[0], 3) + " m per cell (known)";
  const json& spread = field(sc, "log_spread");
  const auto percent = [](const json& v) {
    if (!v.is_number()) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof buf, "+-%.0f%%", 100.0 * (std::exp(v.get<double>()) - 1.0));
    return std::string(buf);
  };
  const bool two = spread.is_array() && spread.size() == 2;
  return fixed(m[0], 3) + " x " + fixed(m[1], 3) + " m per cell (" + (two ? percent(spread[0]) : "-") + ", " +
         (two ? percent(spread[1]) : "-") + "), " + text(field(sc, "active_layers")) + " of " +
         text(field(sc, "layers")) + " scale layers active";
}

// Continuous mode: "x 12.34 y 5.67 cells, yaw 87.1 deg, std 0.21 cells 3.2 deg, 1234 particles,
// rival 0.02" (the position std is the larger axis of the covariance).
std::string pose_line(const json& p) {
  const json& cov = field(p, "covariance_cells2");
  std::string spread = "-";
  if (cov.is_array() && cov.size() == 3 && cov[0].is_number() && cov[1].is_number() && cov[2].is_number()) {
    const double xx = cov[0].get<double>(), xy = cov[1].get<double>(), yy = cov[2].get<double>();
    const double tr = xx + yy, det = xx * yy - xy * xy;
    spread = fixed(json(std::sqrt(std::max(0.0, 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det))))), 2);
  }
  const auto deg = [](const json& v) { return v.is_number() ? fixed(json(v.get<double>() * 180.0 / std::numbers::pi), 1) : std::string("-"); };
  return "x " + fixed(field(p, "x_cells"), 2) + " y " + fixed(field(p, "y_cells"), 2) + " cells, yaw " +
         deg(field(p, "yaw_rad")) + " deg, std " + spread + " cells " + deg(field(p, "yaw_std_rad")) + " deg, " +
         text(field(p, "particles")) + " particles, rival " + fixed(field(p, "rival_mass"), 2);
}

std::string goal_line(const json& s) {
  const json& goal = field(s, "goal");
  if (!goal.is_object()) return "none";
  const json& path = field(s, "path");
  return cell(goal) + "   path " + (path.is_array() ? std::to_string(path.size()) : std::string("-")) + " cells";
}

std::string hypotheses_line(const json& s) {
  const json& hs = field(s, "hypotheses");
  if (!hs.is_array() || hs.empty()) return "-";
  std::string out;
  for (const json& h : hs) {
    if (!out.empty()) out += " | ";
    out += pose(h) + " " + fixed(field(h, "mass"), 2);
  }
  return out;
}

std::string command_line(const json& s) {
  const json& c = field(s, "last_command");
  const std::string name = text(field(c, "name"), "");
  return name.empty() ? "none yet" : name + ": " + text(field(c, "result"));
}

std::string controller_line(const json& s) {
  const json& c = field(s, "controller");
  const std::string active = text(field(c, "active"), "none");
  if (active.empty() || active == "none") return "none";
  return active + " -> " + text(field(c, "target")) + ", " + fixed(field(c, "remaining"), 2) + " " +
         text(field(c, "remaining_unit"), "") + " left";
}

std::string obstacle_line(const json& s) {
  const json& o = field(s, "obstacle");
  const bool blocked = field(o, "blocked").is_boolean() && field(o, "blocked").get<bool>();
  const std::string verdict = text(field(o, "verdict"), "");
  std::string line = blocked ? "BLOCKED" : "clear";
  if (!verdict.empty() && verdict != "clear") line += " (" + verdict + ")";
  const json& nearest = field(o, "nearest_m");
  line += nearest.is_number() ? ", nearest " + fixed(nearest, 2) + " m ahead" : ", nothing ahead";
  return line + " (stops within " + fixed(field(o, "reach_m"), 2) + " m), scan " + fixed(field(o, "scan_age_s"), 2) +
         " s old";
}

// "fused (4 depth views)", "rgb (4 colour views)", or "lidar (perception fused: sim depth camera: no frame ...)" when the
// camera let the measurement down. Older daemons send no perception: "lidar".
std::string perception_line(const json& s) {
  const json& p = field(s, "perception");
  if (!p.is_object()) return "lidar";
  const std::string mode = text(field(p, "mode"), "lidar"), using_now = text(field(p, "using"), "lidar");
  const std::string note = text(field(p, "note"), "");
  std::string out = using_now;
  if (using_now != "lidar") {
    out += " (" + text(field(p, "views")) + (using_now == "rgb" ? " colour views" : " depth views");
    const json& share = field(p, "occupied_share");
    if (share.is_number() && share.get<double>() >= 0.0)
      out += ", " + std::to_string(static_cast<int>(std::lround(100.0 * share.get<double>()))) + "% occupied";
    out += ")";
  }
  if (using_now != mode) out += " (perception " + mode + ")";
  return note.empty() ? out : out + ": " + note;
}

std::string devices_line(const json& s) {
  const json& d = field(s, "devices");
  if (!d.is_object() || d.empty()) return "none";
  std::string out;
  for (auto it = d.begin(); it != d.end(); ++it) {
    if (!out.empty()) out += ", ";
    out += it.key() + " " + text(it.value());
  }
  return out;
}

std::string faults_line(const json& s) {
  const json& f = field(s, "faults");
  const bool latched = field(f, "latched").is_boolean() && field(f, "latched").get<bool>();
  std::string out;
  const json& active = field(f, "active");
  if (active.is_array())
    for (const json& a : active) out += (out.empty() ? "" : "; ") + text(a);
  if (out.empty()) out = "none";
  return latched ? "LATCHED: " + out : out;
}

std::string loop_line(const json& s) {
  const json& l = field(s, "loop");
  const json& period = field(l, "period_s");
  const std::string rate =
      period.is_number() && period.get<double>() > 0 ? fixed(json(1.0 / period.get<double>()), 0) + " Hz" : "- Hz";
  return rate + ", " + text(field(l, "iterations")) + " iterations, " + text(field(l, "overruns")) + " overruns, " +
         text(field(l, "skipped")) + " skipped, wake-up p50 " + fixed(field(l, "wake_latency_p50_us"), 0) + " p99 " +
         fixed(field(l, "wake_latency_p99_us"), 0) + " max " + fixed(field(l, "wake_latency_max_us"), 0) + " us";
}

}  // namespace

std::string format_status_line(const json& s) {
  const std::string last = text(field(field(s, "last_command"), "name"), "");
  const json& sc = field(s, "scale");
  const bool estimated = field(sc, "estimated").is_boolean() && field(sc, "estimated").get<bool>();
  const json& m = field(sc, "m_per_cell");
  const std::string scale =
      estimated && m.is_array() && m.size() == 2 ? "  scale " + fixed(m[0], 2) + "x" + fixed(m[1], 2) + " m" : "";
  return padded(text(field(s, "mode")), 10) + " iteration " + integer(field(s, "iteration"), 4) + "  estimate " +
         pose(field(s, "estimate")) + "  confidence " + fixed(field(s, "confidence"), 2) + scale + "  last " +
         (last.empty() ? "-" : last) + (faults_line(s) == "none" ? "" : "  fault " + faults_line(s));
}

std::string format_truth_cell(const json& metrics) {
  const json& c = field(field(metrics, "sim_truth"), "cell");
  if (!c.is_array() || c.size() != 2 || !c[0].is_number_integer() || !c[1].is_number_integer()) return "unknown";
  return "(" + c[0].dump() + ", " + c[1].dump() + ")";
}

std::string format_status(const json& s) {
  std::ostringstream out;
  line(out, "mode", mode_line(s));
  line(out, "estimate", estimate_line(s));
  if (s.is_object() && s.contains("pose")) line(out, "pose", pose_line(s["pose"]));
  line(out, "scale", scale_line(s));
  line(out, "goal", goal_line(s));
  line(out, "hypotheses", hypotheses_line(s));
  line(out, "command", command_line(s));
  line(out, "controller", controller_line(s));
  line(out, "obstacle", obstacle_line(s));
  line(out, "perception", perception_line(s));
  line(out, "devices", devices_line(s));
  line(out, "faults", faults_line(s));
  line(out, "loop", loop_line(s));
  return out.str();
}

}  // namespace cmn::ctl
