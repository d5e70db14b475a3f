#include "planning/full_planner.hpp"

#include <string>

#include "common/errors.hpp"

namespace adfield {

void FullPlannerParams::validate(const char* where) const {
  detector.validate(where);
  destination.validate(where);
  require_at_least(where, "identify-phases", identify_phases, 0);
  require_at_least(where, "identify-steps", identify_steps, 1);
}

FullPlanner::FullPlanner(std::unique_ptr<Planner> controller, const FullPlannerParams& p, std::uint64_t seed,
                         std::string name)
    : controller_(std::move(controller)), p_(p), rng_(seed), name_(std::move(name)), detector_(p.detector) {
  p.validate("FullPlanner");
}

int FullPlanner::identify_window(int k, const IdentifySchedule& s) {
  // Until the detector first fires (a plume too weak for z_min, or a controller that never
  // settles) the schedule's windows are offered like a baseline's: the gates decide.
  if (log_.detections.empty()) return Planner::identify_window(k, s);
  if (mode_ != Mode::identify || k - detected_at_ < p_.identify_steps) return -1;
  choose_next_ = true;  // act(k) picks the destination
  return detected_at_;
}

int FullPlanner::control(const PlannerInput& in) {
  if (detector_.add(in.filter.value(), in.filter.gradient()) && mode_ == Mode::control) {
    log_.detections.push_back(in.k);
    if (p_.identify_phases == 0 || phases_ < p_.identify_phases) {
      mode_ = Mode::identify;
      detected_at_ = in.k;
      ++phases_;
    } else {
      choose_next_ = true;  // identified already: on to the next destination
    }
  } else if (mode_ == Mode::control && (detector_.lost() || (p_.detector.search_when_settled && detector_.settled()))) {
    // Nothing in view to climb, or stopped at a plume too weak to detect: search elsewhere from
    // the next step.
    choose_next_ = true;
  }
  return controller_->act(in);
}

int FullPlanner::act(const PlannerInput& in) {
  if (!visited_) visited_ = std::make_unique<VisitedMap>(in.grid);
  visited_->mark(in.formation, in.centre);
  if (choose_next_) {
    choose_next_ = false;
    DestinationChoice d;
    bool chosen = false;
    if (p_.destination.rule == DestinationRule::uncertainty) {
      Frame mean, sd;
      if (!in.posterior || !(*in.posterior)(mean, sd))
        throw ParameterError(
            "--destination-rule uncertainty: the reconstruction has no uncertainty map (use --recon smoother)");
      chosen = choose_destination_uncertainty(in.grid, in.formation, *visited_, in.centre, p_.destination, mean, sd,
                                              rng_, d);
    } else {
      chosen = choose_destination(in.grid, in.formation, *visited_, in.centre, p_.destination, rng_, d);
    }
    if (chosen) {
      d.k = in.k;
      destination_ = d.chosen;
      log_.destinations.push_back(std::move(d));
      mode_ = Mode::transit;
    } else {
      mode_ = Mode::control;  // nothing left unvisited at distance d: keep following the plume
    }
    detector_.reset();
  }
  if (mode_ == Mode::transit) {
    if (in.centre != destination_) return step_towards(in.centre, destination_);
    mode_ = Mode::control;
    detector_.reset();
  }
  return control(in);
}

}  // namespace adfield
