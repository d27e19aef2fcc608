#pragma once
// Exploration that drives where the hypotheses disagree (issue 11, "the maps that still fail").
// Forward-until-a-wall explores blindly: in a building with long rows of identical offices the
// belief stays split between them while the robot drives down a corridor that looks the same from
// every one (docs/accuracy.md §4: willow_garage and mit_building31 localize in 80-90% of trials
// but too late to reach a goal). This looks a few steps ahead instead.
//
// For the `hypotheses` most probable states (cell, heading) of the belief and each of three short
// plans (drive straight on; turn left, then drive; turn right, then drive), every hypothesis is
// moved through the plan on the map (a forward move into an occupied cell leaves it in place and
// is itself seen: the robot would be blocked), and at each step it "sees" the map's k x k
// neighbourhood around its cell turned into the robot's frame (the view the filter compares
// scans with; k = the filter's patch). Hypotheses that would see the same sequence cannot be told
// apart by that plan; the plan's value is the entropy (nats) of the partition of their mass by
// sequence: the information the plan is expected to give if the views are seen without error.
// The best plan wins if it beats driving straight on by `turn_margin_nats` (a turn costs a step
// and gains no view by itself); when no plan tells any hypotheses apart, choose() says so and the
// caller explores as before.
//
// Pure code: buffers sized at construction, no allocation per call.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "daemon/planning/actions.hpp"
#include "estimators/coarse_map.hpp"
#include "estimators/discrete_bayes_filter.hpp"

namespace cmn {

struct InformationExplorerParams {
  int hypotheses = 128;          // most probable states considered, 2..1024
  int horizon_steps = 6;         // steps of each plan (the turn counts as one), 1..16
  int patch_cells = 5;           // side of the neighbourhood a hypothesis sees, 3, 5 or 7
  double turn_margin_nats = 0.05;  // a turning plan must give this much more than straight on
  double min_information_nats = 0.01;  // below this nothing is told apart: no choice
};

struct ExplorationChoice {
  Action action = Action::kForward;
  double information_nats = 0.0;  // of the chosen plan
};

class InformationExplorer {
 public:
  // Throws std::invalid_argument for parameters out of range. The map is copied.
  InformationExplorer(const CoarseMap& map, const InformationExplorerParams& params);

  // The first action of the most informative plan over the belief's most probable states, or
  // nothing when no plan tells them apart. `forward_allowed` false (the scan shows a wall ahead)
  // leaves only the turning plans.
  std::optional<ExplorationChoice> choose(const DiscreteBayesFilter& belief, bool forward_allowed);
  // The same over these states and masses (at most `hypotheses` of them are used).
  std::optional<ExplorationChoice> choose(std::span<const Hypothesis> states, bool forward_allowed);

  // The information of each plan (straight, left, right) from the last choose(): for tests.
  std::span<const double> last_information() const { return information_; }

 private:
  // The view from (cell, heading): bit b set when the b-th cell of the robot-frame patch is free.
  std::uint64_t view(CellIndex cell, Heading h) const;
  double plan_information(int plan, std::size_t count);
  std::optional<ExplorationChoice> best_plan(std::size_t count, bool forward_allowed);  // over top_

  CoarseMap map_;
  InformationExplorerParams params_;
  std::vector<Hypothesis> top_;
  // Per hypothesis: a running hash of the views along the plan, and its mass; sorted to group.
  struct Keyed {
    std::uint64_t key = 0;
    double p = 0.0;
  };
  std::vector<Keyed> keyed_;
  std::vector<double> information_ = std::vector<double>(3, 0.0);
};

}  // namespace cmn
