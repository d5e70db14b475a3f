#pragma once
// The source's full loop (its Fig. 2): a controller (the DQN) climbs to a peak; when the
// stationary-state detector fires, the controller keeps running for M steps while the formation
// follows the plume (the identification phase: the planner then hands the episode loop the
// window to identify theta and v from); a destination is chosen (destination.hpp) and reached by
// straight moves while measuring; then the controller again with fresh detector buffers. A later
// detection starts the cycle again. Before the first detection the schedule's windows are offered,
// as by a planner without an identification phase.
#include <cstdint>
#include <memory>
#include <random>

#include "planning/destination.hpp"
#include "planning/detector.hpp"
#include "planning/planner.hpp"

namespace adfield {

struct FullPlannerParams {
  DetectorParams detector;
  DestinationParams destination;
  int identify_steps = 50;  ///< M: controller steps after a detection before identifying
  /// How many detections start an identification phase; later ones go straight to a new
  /// destination (more of the episode spent exploring). 0: every detection, as the source does;
  /// the default 2 keeps two windows to take the median of (measured: docs/estimation.md).
  int identify_phases = 2;

  void validate(const char* where) const;
};

class FullPlanner : public Planner {
 public:
  FullPlanner(std::unique_ptr<Planner> controller, const FullPlannerParams& p, std::uint64_t seed, std::string name);
  int act(const PlannerInput& in) override;
  std::string name() const override { return name_; }
  Mode mode() const override { return mode_; }
  int identify_window(int k, const IdentifySchedule& s) override;
  const PlannerLog* log() const override { return &log_; }

 private:
  int control(const PlannerInput& in);

  std::unique_ptr<Planner> controller_;
  FullPlannerParams p_;
  std::mt19937_64 rng_;
  std::string name_;
  StationaryDetector detector_;
  std::unique_ptr<VisitedMap> visited_;
  Mode mode_ = Mode::control;
  int detected_at_ = -1;
  int phases_ = 0;
  bool choose_next_ = false;
  Cell destination_;
  PlannerLog log_;
};

}  // namespace adfield
