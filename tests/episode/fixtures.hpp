#pragma once
// Test fixtures: the DESIGN's field-1 simulated in memory, and a planner that follows a script.
#include <functional>

#include "field/field_config.hpp"
#include "field/initial.hpp"
#include "field/series.hpp"
#include "field/solver.hpp"
#include "planning/planner.hpp"

inline adfield::FieldSeries simulate(const adfield::FieldConfig& cfg) {
  adfield::FieldSeries s;
  s.name = cfg.name;
  s.grid = cfg.grid;
  s.params = cfg.params;
  s.ts = cfg.ts;
  s.steps = cfg.steps;
  adfield::Frame z = adfield::gaussian_blobs(cfg.grid, cfg.blobs);
  adfield::Solver solver(cfg.grid, cfg.params, cfg.ts);
  for (int k = 0; k <= cfg.steps; ++k) {
    if (k > 0) solver.step(z);
    s.z.insert(s.z.end(), z.data(), z.data() + z.size());
  }
  return s;
}

inline const adfield::FieldSeries& field1() {
  static const adfield::FieldSeries f =
      simulate(adfield::load_field_config(std::string(ADFIELD_SOURCE_DIR) + "/configs/field-1.toml"));
  return f;
}

inline const adfield::FieldSeries& test_field1() {
  static const adfield::FieldSeries f =
      simulate(adfield::load_field_config(std::string(ADFIELD_SOURCE_DIR) + "/configs/test-field-1.toml"));
  return f;
}

/// Moves towards target(k) one cell per step.
class ScriptedPlanner : public adfield::Planner {
 public:
  explicit ScriptedPlanner(std::function<adfield::Cell(int)> target) : target_(std::move(target)) {}
  int act(const adfield::PlannerInput& in) override { return adfield::step_towards(in.centre, target_(in.k + 1)); }
  std::string name() const override { return "scripted"; }

 private:
  std::function<adfield::Cell(int)> target_;
};
