#pragma once
// Planners choose one of the nine actions per step from what the formation knows: the filter's
// estimate at the centre and where the centre is. The baselines need no network.
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "estimation/kalman.hpp"
#include "sensing/formation.hpp"

namespace adfield {

/// The map's posterior at the current step, for planners that plan on the uncertainty: fills
/// mean and standard deviation (whole grid) and returns true; false when the reconstruction has
/// none (insert).
using PosteriorFn = std::function<bool(Frame& mean, Frame& sd)>;

struct PlannerInput {
  int k;
  Cell centre;
  const CooperativeKF& filter;
  const Grid& grid;
  const FormationParams& formation;
  const PosteriorFn* posterior = nullptr;  ///< computed only when asked (costs one variance map)
};

/// What the planner is doing at a step (recorded per step in the episode file): following its
/// controller (the DQN, or a baseline's own rule), letting it run while identifying, or moving
/// straight to a destination.
enum class Mode : int { control = 0, identify = 1, transit = 2 };
inline constexpr const char* kModeNames = "0 control, 1 identify, 2 transit";

/// When a planner without its own identification phase offers its track to the estimators: every
/// `every` steps, the last `window` steps (the gates then decide what the trajectory allowed).
struct IdentifySchedule {
  int every = 25;
  int window = 60;
};

/// A destination the planner chose, with every candidate it weighed (DESIGN item 4).
struct DestinationChoice {
  int k = 0;
  Cell chosen;
  std::vector<Cell> candidates;
  std::vector<double> weights;
};

/// What a planner decided beyond its actions, for the episode file.
struct PlannerLog {
  std::vector<int> detections;  ///< steps at which the stationary-state detector fired
  std::vector<DestinationChoice> destinations;
};

class Planner {
 public:
  virtual ~Planner() = default;
  /// The action for step k (0..8, see Action).
  virtual int act(const PlannerInput& in) = 0;
  virtual std::string name() const = 0;
  /// The mode of the action act() returned last.
  virtual Mode mode() const { return Mode::control; }
  /// Called once per step k after the filter update, before act(): the first step of a window
  /// [k0, k] over which the episode loop is to identify theta and v now, or -1 for none. The
  /// default follows the schedule; a planner with its own identification phase overrides it.
  virtual int identify_window(int k, const IdentifySchedule& s) {
    return k + 1 >= s.window && k % s.every == 0 ? k + 1 - s.window : -1;
  }
  /// Detections and destinations, for planners that make them.
  virtual const PlannerLog* log() const { return nullptr; }
};

/// Actions that keep every robot on the grid.
std::vector<int> valid_actions(const Grid& g, const FormationParams& f, Cell centre);
/// Moves one cell per axis towards goal (8-connected).
int step_towards(Cell from, Cell goal);

/// Boustrophedon sweep: lanes along the columns, lane spacing = view-scope width (2h+1), turning
/// at the formation's reachable edges and reversing at the last lane.
class LawnmowerPlanner : public Planner {
 public:
  int act(const PlannerInput& in) override;
  std::string name() const override { return "lawnmower"; }

 private:
  bool started_ = false;
  bool crossing_ = false;
  int lane_ = 0, side_ = 0, row_dir_ = 1;
};

/// Greedy ascent: the valid action whose direction best matches the filter's gradient; stays
/// when the gradient is below min_gradient.
class GradientPlanner : public Planner {
 public:
  explicit GradientPlanner(double min_gradient = 1e-3) : min_gradient_(min_gradient) {}
  int act(const PlannerInput& in) override;
  std::string name() const override { return "gradient"; }

 private:
  double min_gradient_;
};

/// Seeded random walk over the valid actions.
class RandomPlanner : public Planner {
 public:
  explicit RandomPlanner(std::uint64_t seed) : rng_(seed) {}
  int act(const PlannerInput& in) override;
  std::string name() const override { return "random"; }

 private:
  std::mt19937_64 rng_;
};

/// Names accepted by make_planner.
const std::vector<std::string>& baseline_planner_names();
/// Builds a baseline planner by name; throws UsageError listing the known names.
std::unique_ptr<Planner> make_baseline_planner(const std::string& name, std::uint64_t seed);

}  // namespace adfield
