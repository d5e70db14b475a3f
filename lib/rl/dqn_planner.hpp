#pragma once
// The trained network as a planner: the greedy action for the filter's state (DESIGN "The
// planner" item 1), with no stationary detection or exploration ("dqn-only"). Like every
// baseline, it is greedy over the moves that keep all robots on the grid, unless built unmasked:
// the network never sees the position, so near an edge its best action may leave the domain,
// which ends the episode with -R_max.
#include "planning/planner.hpp"
#include "rl/mlp.hpp"

namespace adfield {

class DqnOnlyPlanner : public Planner {
 public:
  explicit DqnOnlyPlanner(Mlp net, bool masked = true) : net_(std::move(net)), masked_(masked) {}
  int act(const PlannerInput& in) override {
    const Eigen::VectorXf q = net_.q(make_obs(in.filter, net_.scale));
    if (!masked_) {
      Eigen::Index best = 0;
      q.maxCoeff(&best);
      return static_cast<int>(best);
    }
    int best = -1;
    for (int a : valid_actions(in.grid, in.formation, in.centre))
      if (best < 0 || q[a] > q[best]) best = a;
    return best;
  }
  std::string name() const override { return "dqn-only"; }

 private:
  Mlp net_;
  bool masked_;
};

}  // namespace adfield
