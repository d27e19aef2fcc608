#include "tools/cmn-sim/trace.hpp"

#include <cstdint>
#include <span>
#include <sstream>
#include <string>

#include "estimators/map_io/atomic_file.hpp"

namespace cmn::sim {

void write_trace(const std::filesystem::path& csv, const Scenario& sc, const std::vector<TrialFrame>& frames) {
  std::ostringstream out;
  out << "step,true_row,true_col,true_heading,mode,action,est_row,est_col,est_heading,confidence,measured,"
         "wall_ahead\n";
  for (const TrialFrame& f : frames) {
    const Decision& d = f.decision;
    const bool acted = d.mode != NavMode::kArrived;
    out << f.step << ',' << f.true_cell.row << ',' << f.true_cell.col << ','
        << heading_name(sc.reg.heading_of(f.true_pose.yaw_rad)) << ',' << nav_mode_name(d.mode) << ','
        << (acted ? action_name(d.action) : "none") << ',' << d.estimate.cell.row << ',' << d.estimate.cell.col
        << ',' << heading_name(d.estimate.heading) << ',' << d.confidence << ',' << (d.measured ? 1 : 0) << ','
        << (d.wall_ahead ? 1 : 0) << '\n';
  }
  const std::string text = out.str();
  write_file_atomically(csv, std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

}  // namespace cmn::sim
