#pragma once
// The trained network as a planner: the greedy action for the filter's state (DESIGN "The
// planner" item 1), with no stationary detection or exploration ("dqn-only").
#include "planning/planner.hpp"
#include "rl/mlp.hpp"

namespace adfield {

class DqnOnlyPlanner : public Planner {
 public:
  explicit DqnOnlyPlanner(Mlp net) : net_(std::move(net)) {}
  int act(const PlannerInput& in) override { return net_.greedy(make_obs(in.filter, net_.scale)); }
  std::string name() const override { return "dqn-only"; }

 private:
  Mlp net_;
};

}  // namespace adfield
