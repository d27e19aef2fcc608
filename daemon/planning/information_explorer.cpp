#include "daemon/planning/information_explorer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cmn {

namespace {

constexpr int kPlans = 3;  // straight on; turn left, then straight; turn right, then straight
constexpr std::uint64_t kBlocked = std::uint64_t{1} << 63;  // the forward move was stopped

// A sequence of views as one key: 64-bit mixing (splitmix64's finaliser), so that equal sequences
// get equal keys and different ones collide with probability about 2^-64.
std::uint64_t mixed(std::uint64_t key, std::uint64_t view) {
  std::uint64_t z = key ^ (view + 0x9e3779b97f4a7c15ULL + (key << 6) + (key >> 2));
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("information explorer: " + what);
}

}  // namespace

InformationExplorer::InformationExplorer(const CoarseMap& map, const InformationExplorerParams& params)
    : map_(map), params_(params) {
  check(params.hypotheses >= 2 && params.hypotheses <= 1024, "hypotheses must be in [2, 1024]");
  check(params.horizon_steps >= 1 && params.horizon_steps <= 16, "horizon_steps must be in [1, 16]");
  check(params.patch_cells == 3 || params.patch_cells == 5 || params.patch_cells == 7, "patch_cells must be 3, 5 or 7");
  check(params.turn_margin_nats >= 0.0 && std::isfinite(params.turn_margin_nats), "turn_margin_nats must be >= 0");
  check(params.min_information_nats >= 0.0 && std::isfinite(params.min_information_nats),
        "min_information_nats must be >= 0");
  top_.resize(static_cast<std::size_t>(params.hypotheses));
  keyed_.resize(static_cast<std::size_t>(params.hypotheses));
}

std::uint64_t InformationExplorer::view(CellIndex cell, Heading h) const {
  const CellIndex fwd = step({0, 0}, h), left = step({0, 0}, turned_left(h));
  const int r = params_.patch_cells / 2;
  std::uint64_t code = 0;
  int bit = 0;
  for (int f = -r; f <= r; ++f)
    for (int l = -r; l <= r; ++l, ++bit) {
      const CellIndex c{cell.row + f * fwd.row + l * left.row, cell.col + f * fwd.col + l * left.col};
      if (map_.is_free(c)) code |= std::uint64_t{1} << bit;
    }
  return code;
}

double InformationExplorer::plan_information(int plan, std::size_t count) {
  double total = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    CellIndex cell = top_[i].cell;
    Heading h = top_[i].heading;
    std::uint64_t key = 0;
    for (int s = 0; s < params_.horizon_steps; ++s) {
      if (s == 0 && plan != 0) {
        // A turn in place: the scan after it shows what the one before showed.
        h = plan == 1 ? turned_left(h) : turned_right(h);
        continue;
      }
      const CellIndex next = step(cell, h);
      std::uint64_t seen = 0;
      if (map_.is_free(next)) {
        cell = next;
      } else {
        seen = kBlocked;
      }
      key = mixed(key, seen | view(cell, h));
    }
    keyed_[i] = {key, top_[i].p};
    total += top_[i].p;
  }
  if (!(total > 0.0)) return 0.0;
  std::sort(keyed_.begin(), keyed_.begin() + static_cast<std::ptrdiff_t>(count),
            [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
  double entropy = 0.0;
  for (std::size_t i = 0; i < count;) {
    double group = 0.0;
    std::size_t j = i;
    for (; j < count && keyed_[j].key == keyed_[i].key; ++j) group += keyed_[j].p;
    const double q = group / total;
    if (q > 0.0) entropy -= q * std::log(q);
    i = j;
  }
  return entropy;
}

std::optional<ExplorationChoice> InformationExplorer::choose(const DiscreteBayesFilter& belief, bool forward_allowed) {
  return best_plan(belief.top_k(top_), forward_allowed);
}

std::optional<ExplorationChoice> InformationExplorer::choose(std::span<const Hypothesis> states, bool forward_allowed) {
  const std::size_t count = std::min(states.size(), top_.size());
  std::copy_n(states.begin(), count, top_.begin());
  return best_plan(count, forward_allowed);
}

std::optional<ExplorationChoice> InformationExplorer::best_plan(std::size_t count, bool forward_allowed) {
  for (int plan = 0; plan < kPlans; ++plan)
    information_[static_cast<std::size_t>(plan)] = count < 2 ? 0.0 : plan_information(plan, count);
  const double straight = forward_allowed ? information_[0] : -1.0;
  const double left = information_[1], right = information_[2];
  ExplorationChoice best{Action::kForward, straight};
  const double turn = std::max(left, right);
  // A turn must pay for its step; without the way ahead, any turn beats none.
  if (!forward_allowed || turn > straight + params_.turn_margin_nats)
    best = left >= right ? ExplorationChoice{Action::kTurnLeft, left} : ExplorationChoice{Action::kTurnRight, right};
  if (best.information_nats < params_.min_information_nats) return std::nullopt;
  return best;
}

}  // namespace cmn
