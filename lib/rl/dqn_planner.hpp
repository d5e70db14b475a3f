#pragma once
// The trained network as a planner: the greedy action for the filter's state (DESIGN "The
// planner" item 1), with no stationary detection or exploration ("dqn-only"). Like every
// baseline, it is greedy over the moves that keep all robots on the grid, unless built unmasked:
// the network never sees the position, so near an edge its best action may leave the domain,
// which ends the episode with -R_max.
#include "planning/planner.hpp"
#include "rl/mlp.hpp"

namespace adfield {

/// The action with the largest of the nine q values among those that keep every robot on the grid
/// (lowest index on ties): how dqn-only, and dqn-train's evaluations, deploy the network.
inline int best_inside(const float* q, const Grid& g, const FormationParams& f, Cell centre) {
  int best = -1;
  for (int a : valid_actions(g, f, centre))
    if (best < 0 || q[a] > q[best]) best = a;
  return best;
}

class DqnOnlyPlanner : public Planner {
 public:
  explicit DqnOnlyPlanner(Mlp net, bool masked = true) : net_(std::move(net)), masked_(masked) {}
  int act(const PlannerInput& in) override {
    const Obs obs = make_obs(in.filter, net_.scale);
    if (!masked_) return net_.greedy(obs);
    return best_inside(net_.q(obs).data(), in.grid, in.formation, in.centre);
  }
  std::string name() const override { return "dqn-only"; }

 private:
  Mlp net_;
  bool masked_;
};

}  // namespace adfield
