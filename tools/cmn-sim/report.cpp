#include "tools/cmn-sim/report.hpp"

#include <stdexcept>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace cmn::sim {

std::pair<double, double> wilson_ci95(int k, int n) {
  if (n <= 0) return {0.0, 1.0};
  constexpr double z = 1.959963984540054;
  const double p = static_cast<double>(k) / n;
  const double z2n = z * z / n;
  const double centre = (p + z2n / 2.0) / (1.0 + z2n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2n / (4.0 * n)) / (1.0 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

Summary summarize(const std::vector<TrialResult>& results) {
  Summary s;
  s.trials = static_cast<int>(results.size());
  if (results.empty()) return s;
  int succ = 0, loc = 0, false_arr = 0, ambiguous = 0;
  double spl = 0.0, steps = 0.0;
  long collisions = 0, forwards = 0;
  std::vector<int> converge;
  for (const TrialResult& r : results) {
    collisions += r.collisions;
    forwards += r.forward_actions;
    s.rival_checks += r.rival_checks;
    s.rivals_found += r.rivals_found;
    s.rivals_found_when_right += r.rivals_found_when_right;
    succ += r.success() ? 1 : 0;
    loc += r.localized ? 1 : 0;
    false_arr += (r.declared_arrival && !r.reached_goal) ? 1 : 0;
    ambiguous += r.ambiguous ? 1 : 0;
    spl += r.spl;
    steps += r.steps;
    if (r.steps_to_converge) converge.push_back(*r.steps_to_converge);
  }
  const double n = s.trials;
  if (forwards > 0) s.collisions_per_1000_forward = 1000.0 * static_cast<double>(collisions) / static_cast<double>(forwards);
  s.scale_estimated = results.front().scale_estimated;
  if (s.scale_estimated) {
    int within = 0;
    std::array<std::vector<double>, 2> err;
    for (const TrialResult& r : results) {
      within += r.success() && r.scale_within_10pct() ? 1 : 0;
      for (std::size_t a = 0; a < 2; ++a)
        err[a].push_back(std::abs(r.scale_estimate_m_per_cell[a] / r.scale_truth_m_per_cell[a] - 1.0));
    }
    if (succ > 0) s.scale_within_10pct_rate = static_cast<double>(within) / succ;
    for (std::size_t a = 0; a < 2; ++a) {
      std::sort(err[a].begin(), err[a].end());
      s.median_scale_error[a] = err[a][err[a].size() / 2];
    }
  }
  std::vector<double> pos, yaw, recovery;
  int kidnapped = 0, recovered = 0;
  for (const TrialResult& r : results) {
    if (r.median_position_error_cells) pos.push_back(*r.median_position_error_cells);
    if (r.median_yaw_error_deg) yaw.push_back(*r.median_yaw_error_deg);
    if (r.kidnapped_at_step) {
      ++kidnapped;
      if (r.recovered_after_steps) recovery.push_back(*r.recovered_after_steps);
      recovered += r.recovered_after_steps && *r.recovered_after_steps <= 100 ? 1 : 0;
    }
  }
  const auto median_of = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t m = v.size();
    return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
  };
  if (!pos.empty()) s.median_position_error_cells = median_of(pos);
  if (!yaw.empty()) s.median_yaw_error_deg = median_of(yaw);
  if (kidnapped > 0) s.recovered_within_100_rate = static_cast<double>(recovered) / kidnapped;
  if (!recovery.empty()) s.median_recovery_steps = median_of(recovery);
  if (results.front().goals_requested > 1) {
    int complete = 0;
    double completed = 0.0;
    for (const TrialResult& r : results) {
      complete += r.goals_completed >= r.goals_requested ? 1 : 0;
      completed += r.goals_completed;
    }
    s.goal_sequences_complete_rate = complete / static_cast<double>(results.size());
    s.mean_goals_completed = completed / static_cast<double>(results.size());
  }
  s.success_rate = succ / n;
  s.success_ci95 = wilson_ci95(succ, s.trials);
  s.localization_rate = loc / n;
  s.false_arrival_rate = false_arr / n;
  s.ambiguous_rate = ambiguous / n;
  s.mean_spl = spl / n;
  s.mean_steps = steps / n;
  if (!converge.empty()) {
    std::sort(converge.begin(), converge.end());
    const std::size_t m = converge.size();
    s.median_steps_to_converge =
        m % 2 ? converge[m / 2] : 0.5 * (converge[m / 2 - 1] + converge[m / 2]);
  }
  return s;
}

nlohmann::json trial_json(const TrialResult& r) {
  nlohmann::json j;
  j["seed"] = r.seed;
  j["start"] = {r.start.row, r.start.col};
  j["goal"] = {r.goal.row, r.goal.col};
  j["start_yaw_rad"] = r.start_yaw_rad;
  j["start_heading"] = heading_name(r.start_heading);
  j["shortest_path_cells"] = r.shortest_path_cells;
  j["shortest_path_octile_cells"] = r.shortest_path_octile_cells;
  j["budget"] = r.budget;
  j["reached_goal"] = r.reached_goal;
  j["declared_arrival"] = r.declared_arrival;
  j["outcome"] = r.declared_arrival ? "arrived" : r.ambiguous ? "ambiguous" : "budget";
  j["success"] = r.success();
  j["localized"] = r.localized;
  j["steps"] = r.steps;
  j["steps_to_converge"] = r.steps_to_converge ? nlohmann::json(*r.steps_to_converge) : nlohmann::json();
  j["distance_m"] = r.distance_m;
  j["collisions"] = r.collisions;
  j["forward_actions"] = r.forward_actions;
  j["panoramas"] = r.panoramas;
  if (r.rival_checks > 0) {
    j["rival_checks"] = r.rival_checks;
    j["rivals_found"] = r.rivals_found;
    j["rivals_found_when_right"] = r.rivals_found_when_right;
  }
  j["steps_off_map"] = r.steps_off_map;
  j["kidnapped_at_step"] = r.kidnapped_at_step ? nlohmann::json(*r.kidnapped_at_step) : nlohmann::json();
  j["sim_seconds"] = r.sim_seconds;
  j["control_ticks"] = r.control_ticks;
  j["timeouts"] = r.timeouts;
  j["final_cell"] = {r.final_cell.row, r.final_cell.col};
  j["final_estimate"] = {r.final_estimate.row, r.final_estimate.col};
  j["spl"] = r.spl;
  const auto opt = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  if (r.median_position_error_cells) {  // continuous navigator
    j["median_position_error_cells"] = *r.median_position_error_cells;
    j["median_yaw_error_deg"] = opt(r.median_yaw_error_deg);
  }
  if (r.kidnapped_at_step) j["recovered_after_steps"] = opt(r.recovered_after_steps);
  if (r.goals_requested > 1) {
    j["goals_requested"] = r.goals_requested;
    j["goals_completed"] = r.goals_completed;
    j["final_goal"] = {r.final_goal.row, r.final_goal.col};
  }
  if (r.scale_estimated) {
    j["scale_estimate_m_per_cell"] = {r.scale_estimate_m_per_cell[0], r.scale_estimate_m_per_cell[1]};
    j["scale_within_10pct"] = r.scale_within_10pct();
  }
  j["scale_truth_m_per_cell"] = {r.scale_truth_m_per_cell[0], r.scale_truth_m_per_cell[1]};
  return j;
}

TrialResult trial_from_json(const nlohmann::json& j) {
  const auto need = [&](const char* key) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(key)) throw std::invalid_argument(std::string("a trial has no \"") + key + "\"");
    return j[key];
  };
  const auto boolean = [&](const char* key) {
    const nlohmann::json& v = need(key);
    if (!v.is_boolean()) throw std::invalid_argument(std::string("trial field \"") + key + "\" is not true/false");
    return v.get<bool>();
  };
  const auto number = [&](const char* key) {
    const nlohmann::json& v = need(key);
    if (!v.is_number()) throw std::invalid_argument(std::string("trial field \"") + key + "\" is not a number");
    return v.get<double>();
  };
  const auto pair = [&](const char* key) {
    const nlohmann::json& v = need(key);
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
      throw std::invalid_argument(std::string("trial field \"") + key + "\" is not a pair of numbers");
    return std::array<double, 2>{v[0].get<double>(), v[1].get<double>()};
  };
  TrialResult r;
  r.seed = static_cast<std::uint64_t>(number("seed"));
  r.reached_goal = boolean("reached_goal");
  r.declared_arrival = boolean("declared_arrival");
  r.localized = boolean("localized");
  r.ambiguous = j.value("outcome", std::string()) == "ambiguous";
  r.steps = static_cast<int>(number("steps"));
  const nlohmann::json& c = need("steps_to_converge");
  if (!c.is_null()) r.steps_to_converge = static_cast<int>(number("steps_to_converge"));
  r.spl = number("spl");
  // Older result files have neither: their collision rate is then unknown, not zero.
  if (j.contains("forward_actions")) {
    r.collisions = static_cast<int>(number("collisions"));
    r.forward_actions = static_cast<int>(number("forward_actions"));
  }
  if (j.contains("panoramas")) r.panoramas = static_cast<int>(number("panoramas"));
  if (j.contains("rival_checks")) {
    r.rival_checks = static_cast<int>(number("rival_checks"));
    r.rivals_found = static_cast<int>(number("rivals_found"));
    r.rivals_found_when_right = static_cast<int>(number("rivals_found_when_right"));
  }
  const nlohmann::json& k = j.contains("kidnapped_at_step") ? j["kidnapped_at_step"] : nlohmann::json();
  if (k.is_number()) r.kidnapped_at_step = k.get<int>();
  if (j.contains("recovered_after_steps") && !j["recovered_after_steps"].is_null())
    r.recovered_after_steps = static_cast<int>(number("recovered_after_steps"));
  if (j.contains("goals_requested")) {
    r.goals_requested = static_cast<int>(number("goals_requested"));
    r.goals_completed = static_cast<int>(number("goals_completed"));
  }
  if (j.contains("median_position_error_cells")) r.median_position_error_cells = number("median_position_error_cells");
  if (j.contains("median_yaw_error_deg") && !j["median_yaw_error_deg"].is_null())
    r.median_yaw_error_deg = number("median_yaw_error_deg");
  if (j.contains("scale_truth_m_per_cell")) r.scale_truth_m_per_cell = pair("scale_truth_m_per_cell");
  if (j.contains("scale_estimate_m_per_cell")) {
    r.scale_estimated = true;
    r.scale_estimate_m_per_cell = pair("scale_estimate_m_per_cell");
  }
  return r;
}

nlohmann::json summary_json(const Summary& s) {
  nlohmann::json j;
  j["trials"] = s.trials;
  j["success_rate"] = s.success_rate;
  j["success_ci95"] = {s.success_ci95.first, s.success_ci95.second};
  j["localization_rate"] = s.localization_rate;
  j["false_arrival_rate"] = s.false_arrival_rate;
  j["ambiguous_rate"] = s.ambiguous_rate;
  j["median_steps_to_converge"] =
      s.median_steps_to_converge ? nlohmann::json(*s.median_steps_to_converge) : nlohmann::json();
  j["mean_spl"] = s.mean_spl;
  j["mean_steps"] = s.mean_steps;
  if (s.collisions_per_1000_forward) j["collisions_per_1000_forward"] = *s.collisions_per_1000_forward;
  if (s.rival_checks > 0) {
    j["rival_checks"] = s.rival_checks;
    j["rivals_found"] = s.rivals_found;
    j["rivals_found_when_right"] = s.rivals_found_when_right;
  }
  const auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  if (s.median_position_error_cells) {
    j["median_position_error_cells"] = *s.median_position_error_cells;
    j["median_yaw_error_deg"] = opt(s.median_yaw_error_deg);
  }
  if (s.goal_sequences_complete_rate) {
    j["goal_sequences_complete_rate"] = *s.goal_sequences_complete_rate;
    j["mean_goals_completed"] = s.mean_goals_completed;
  }
  if (s.recovered_within_100_rate) {
    j["recovered_within_100_rate"] = *s.recovered_within_100_rate;
    j["median_recovery_steps"] = opt(s.median_recovery_steps);
  }
  if (s.scale_estimated) {
    j["scale_within_10pct_rate"] = s.scale_within_10pct_rate ? nlohmann::json(*s.scale_within_10pct_rate) : nlohmann::json();
    j["median_scale_error"] = {s.median_scale_error[0], s.median_scale_error[1]};
  }
  return j;
}

std::string summary_line(const Summary& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "success %5.1f%% [%5.1f, %5.1f]  localized %5.1f%%  false arrivals %4.1f%%  "
                "median converge %s  SPL %.2f  (%d trials)",
                100 * s.success_rate, 100 * s.success_ci95.first, 100 * s.success_ci95.second,
                100 * s.localization_rate, 100 * s.false_arrival_rate,
                s.median_steps_to_converge ? std::to_string(static_cast<int>(*s.median_steps_to_converge)).c_str()
                                           : "-",
                s.mean_spl, s.trials);
  std::string out = buf;
  if (s.ambiguous_rate > 0.0) {
    std::snprintf(buf, sizeof buf, "  ambiguous %.1f%%", 100 * s.ambiguous_rate);
    out += buf;
  }
  if (s.collisions_per_1000_forward && *s.collisions_per_1000_forward > 0.0) {
    std::snprintf(buf, sizeof buf, "  collisions %.1f per 1000 forward", *s.collisions_per_1000_forward);
    out += buf;
  }
  if (s.rivals_found > 0) {
    std::snprintf(buf, sizeof buf, "  rivals found %d of %d checks (%d with the estimate right)", s.rivals_found,
                  s.rival_checks, s.rivals_found_when_right);
    out += buf;
  }
  if (s.median_position_error_cells) {
    std::snprintf(buf, sizeof buf, "  pose error while confident %.2f cells %.1f deg", *s.median_position_error_cells,
                  s.median_yaw_error_deg.value_or(0.0));
    out += buf;
  }
  if (s.goal_sequences_complete_rate) {
    std::snprintf(buf, sizeof buf, "  goal sequences complete %.1f%% (mean %.1f goals)", 100 * *s.goal_sequences_complete_rate,
                  s.mean_goals_completed);
    out += buf;
  }
  if (s.recovered_within_100_rate) {
    std::snprintf(buf, sizeof buf, "  recovered within 100 steps %.1f%% (median %s)", 100 * *s.recovered_within_100_rate,
                  s.median_recovery_steps ? std::to_string(static_cast<int>(*s.median_recovery_steps)).c_str() : "-");
    out += buf;
  }
  if (s.scale_estimated) {
    std::snprintf(buf, sizeof buf, "  scale within 10%%: %s of successes (median error x %.1f%%, y %.1f%%)",
                  s.scale_within_10pct_rate ? (std::to_string(static_cast<int>(std::lround(100 * *s.scale_within_10pct_rate))) + "%").c_str() : "-",
                  100 * s.median_scale_error[0], 100 * s.median_scale_error[1]);
    out += buf;
  }
  return out;
}

std::string markdown_row(const std::string& name, int rows, int cols, const Summary& s) {
  char buf[400];
  std::snprintf(buf, sizeof buf, "| %s | %dx%d | %d | %.1f%% [%.1f, %.1f] | %.1f%% | %.1f%% | %s | %.2f | %.0f |",
                name.c_str(), rows, cols, s.trials, 100 * s.success_rate, 100 * s.success_ci95.first,
                100 * s.success_ci95.second, 100 * s.localization_rate, 100 * s.false_arrival_rate,
                s.median_steps_to_converge ? std::to_string(static_cast<int>(*s.median_steps_to_converge)).c_str() : "-",
                s.mean_spl, s.mean_steps);
  std::string out = buf;
  if (s.scale_estimated) {
    std::snprintf(buf, sizeof buf, " %s |",
                  s.scale_within_10pct_rate ? (std::to_string(static_cast<int>(std::lround(100 * *s.scale_within_10pct_rate))) + "%").c_str() : "-");
    out += buf;
  }
  return out;
}

}  // namespace cmn::sim
