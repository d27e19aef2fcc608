#include "tools/cmn-sim/trace.hpp"

#include <cstdint>
#include <numbers>
#include <span>
#include <sstream>
#include <string>

#include "estimators/map_io/atomic_file.hpp"

namespace cmn::sim {

namespace {

// The most probable (heading, cell) more than one cell from the estimate: the hypothesis the
// robot would have to rule out.
struct Rival {
  CellIndex cell{-1, -1};
  Heading heading = Heading::kEast;
  double p = 0.0;
};

Rival rival_of(const CoarseMap& map, const TrialFrame& f) {
  Rival r;
  for (std::size_t l = 0; l < f.belief.size(); ++l)
    for (int row = 0; row < map.rows(); ++row)
      for (int col = 0; col < map.cols(); ++col) {
        const CellIndex c{row, col};
        const double p = f.belief[l][map.index(c)];
        if (p > r.p && chebyshev(c, f.decision.estimate.cell) > 1) r = {c, f.layer_headings[l], p};
      }
  return r;
}

double mass_within_one(const CoarseMap& map, const TrialFrame& f, CellIndex centre) {
  double m = 0.0;
  for (const auto& layer : f.belief)
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        const CellIndex c{centre.row + dr, centre.col + dc};
        if (map.in_bounds(c)) m += layer[map.index(c)];
      }
  return m;
}


void write_continuous_rows(std::ostringstream& out, const std::vector<TrialFrame>& frames) {
  out << "step,true_row,true_col,mode,true_x_cells,true_y_cells,true_yaw_deg,est_x_cells,est_y_cells,est_yaw_deg,"
         "position_error_cells,yaw_error_deg,updated,confident,mass,second_mass,position_std_cells,particles,"
         "injected,log_evidence,fit_fast,fit_slow,scale_m_per_cell,truth_log_lik,estimate_log_lik,linear_mps,"
         "angular_radps\n";
  for (const TrialFrame& f : frames) {
    if (!f.continuous) continue;
    const ContinuousFrame& c = *f.continuous;
    out << f.step << ',' << f.true_cell.row << ',' << f.true_cell.col << ',' << c.mode << ','
        << c.true_x_cells << ',' << c.true_y_cells << ',' << c.true_yaw_deg << ',' << c.est_x_cells << ','
        << c.est_y_cells << ',' << c.est_yaw_deg << ',' << c.position_error_cells << ',' << c.yaw_error_deg << ','
        << (c.updated ? 1 : 0) << ',' << (c.confident ? 1 : 0) << ',' << c.mass << ',' << c.second_mass << ','
        << c.position_std_cells << ',' << c.particles << ',' << c.injected << ',' << c.log_evidence << ','
        << c.fit_fast << ',' << c.fit_slow << ',' << c.scale_m_per_cell << ',' << c.truth_log_lik << ','
        << c.estimate_log_lik << ',' << c.linear_mps << ','
        << c.angular_radps << '\n';
  }
}

}  // namespace

void write_trace(const std::filesystem::path& csv, const Scenario& sc, const std::vector<TrialFrame>& frames) {
  std::ostringstream out;
  if (!frames.empty() && frames.front().continuous) {
    write_continuous_rows(out, frames);
    const std::string text = out.str();
    write_file_atomically(csv, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
    return;
  }
  out << "step,true_row,true_col,true_heading,mode,action,est_row,est_col,est_heading,confidence,measured,"
         "wall_ahead,truth_area_mass,rival_row,rival_col,rival_heading,rival_mass,log_evidence,true_yaw_deg,trim_deg,scale_x_m_per_cell,scale_x_log_spread,log_uniform_evidence,recovering\n";
  for (const TrialFrame& f : frames) {
    const Decision& d = f.decision;
    const bool acted = d.mode != NavMode::kArrived;
    out << f.step << ',' << f.true_cell.row << ',' << f.true_cell.col << ','
        << heading_name(sc.reg.heading_of(f.true_pose.yaw_rad)) << ',' << nav_mode_name(d.mode) << ','
        << (acted ? action_name(d.action) : "none") << ',' << d.estimate.cell.row << ',' << d.estimate.cell.col
        << ',' << heading_name(d.estimate.heading) << ',' << d.confidence << ',' << (d.measured ? 1 : 0) << ','
        << (d.wall_ahead ? 1 : 0) << ',';
    const Rival r = rival_of(sc.coarse, f);
    out << mass_within_one(sc.coarse, f, f.true_cell) << ',' << r.cell.row << ',' << r.cell.col << ','
        << heading_name(r.heading) << ',' << r.p << ',' << d.log_evidence << ',' << f.true_pose.yaw_rad * 180.0 / std::numbers::pi << ','
        << d.heading_trim_rad * 180.0 / std::numbers::pi << ',' << d.scale.x_m_per_cell << ','
        << d.scale.x_log_spread << ',' << d.log_uniform_evidence << ',' << (d.recovering ? 1 : 0) << '\n';
  }
  const std::string text = out.str();
  write_file_atomically(csv, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

}  // namespace cmn::sim
