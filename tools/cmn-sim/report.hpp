#pragma once
#include <array>
// cmn-sim's results: per-trial records and the summary of docs/DESIGN.md §6.3, as JSON and as a
// one-line table row.

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tools/cmn-sim/trial.hpp"

namespace cmn::sim {

struct Summary {
  int trials = 0;
  double success_rate = 0.0;
  std::pair<double, double> success_ci95{0.0, 0.0};  // Wilson score interval
  double localization_rate = 0.0;
  double false_arrival_rate = 0.0;
  double ambiguous_rate = 0.0;  // ended "ambiguous" (no arrival declared)
  std::optional<double> median_steps_to_converge;
  double mean_spl = 0.0;
  double mean_steps = 0.0;
  // Bumps per 1,000 forward actions, over every trial (none when no trial drove forward).
  std::optional<double> collisions_per_1000_forward;
  int rival_checks = 0, rivals_found = 0, rivals_found_when_right = 0;  // summed over the trials
  bool scale_estimated = false;
  // Of the successful trials, the share whose final scale estimate is within 10% on both axes.
  std::optional<double> scale_within_10pct_rate;
  std::array<double, 2> median_scale_error{0.0, 0.0};  // |estimate / truth - 1| per axis, all trials
  // Continuous navigator: the median over trials of each trial's median pose error while the
  // filter was confident; and of the kidnapped trials, the share back within one cell and 15
  // degrees within 100 steps, and the median steps that took.
  std::optional<double> median_position_error_cells;
  std::optional<double> median_yaw_error_deg;
  std::optional<double> recovered_within_100_rate;
  std::optional<double> median_recovery_steps;
  // Scenario::goals > 1: the share of trials that completed every goal, and the mean completed.
  std::optional<double> goal_sequences_complete_rate;
  double mean_goals_completed = 0.0;
};

// Wilson score interval for k successes in n trials at z = 1.96.
std::pair<double, double> wilson_ci95(int k, int n);
Summary summarize(const std::vector<TrialResult>& results);

nlohmann::json trial_json(const TrialResult& r);
// The fields summarize() needs, read back from trial_json's output (cmn-sim merge). Throws
// std::invalid_argument naming the field when one is missing or of the wrong type.
TrialResult trial_from_json(const nlohmann::json& j);
nlohmann::json summary_json(const Summary& s);

// "success 93.5% [89.3, 96.2]  localized 95.0%  false arrivals 1.0%  median converge 41  SPL 0.61"
std::string summary_line(const Summary& s);
// | name | rows x cols | success [ci95] | localized | false arrivals | median converge | SPL |
std::string markdown_row(const std::string& name, int rows, int cols, const Summary& s);


}  // namespace cmn::sim
