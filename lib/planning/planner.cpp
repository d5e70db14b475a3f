#include "planning/planner.hpp"

#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

std::vector<int> valid_actions(const Grid& g, const FormationParams& f, Cell c) {
  std::vector<int> out;
  for (int a = 0; a < kNumActions; ++a) {
    const Cell d = action_delta(a);
    if (formation_inside(g, f, Cell{c.row + d.row, c.col + d.col})) out.push_back(a);
  }
  return out;
}

int step_towards(Cell from, Cell goal) {
  const int dr = (goal.row > from.row) - (goal.row < from.row);
  const int dc = (goal.col > from.col) - (goal.col < from.col);
  for (int a = 0; a < kNumActions; ++a) {
    const Cell d = action_delta(a);
    if (d.row == dr && d.col == dc) return a;
  }
  return static_cast<int>(Action::stay);
}

int LawnmowerPlanner::act(const PlannerInput& in) {
  const int h = in.formation.h_cells, spacing = in.formation.view_size();
  const int rmin = h, rmax = in.grid.rows - 1 - h, cmin = h, cmax = in.grid.cols - 1 - h;
  const Cell c = in.centre;
  if (!started_) {
    started_ = true;
    lane_ = c.row;
    side_ = (c.col - cmin < cmax - c.col) ? cmax : cmin;  // sweep the longer half first
    row_dir_ = (c.row - rmin < rmax - c.row) ? 1 : -1;
  }
  for (int guard = 0; guard < 4; ++guard) {
    const Cell goal{lane_, side_};
    if (c != goal) return step_towards(c, goal);
    if (!crossing_) {
      // End of a lane: cross to the next one, reversing at the last lane.
      int next = lane_ + row_dir_ * spacing;
      if (next > rmax || next < rmin) {
        const int edge = row_dir_ > 0 ? rmax : rmin;
        if (lane_ != edge) {
          next = edge;
        } else {
          row_dir_ = -row_dir_;
          next = std::clamp(lane_ + row_dir_ * spacing, rmin, rmax);
        }
      }
      lane_ = next;
      crossing_ = true;
    } else {
      side_ = side_ == cmax ? cmin : cmax;
      crossing_ = false;
    }
  }
  return static_cast<int>(Action::stay);
}

int GradientPlanner::act(const PlannerInput& in) {
  const Vec2 g = in.filter.gradient();
  if (g.norm() < min_gradient_) return static_cast<int>(Action::stay);
  int best = static_cast<int>(Action::stay);
  double best_score = -INFINITY;
  for (int a : valid_actions(in.grid, in.formation, in.centre)) {
    const Cell d = action_delta(a);
    if (d.row == 0 && d.col == 0) continue;
    const Vec2 dir = Vec2(d.row, d.col).normalized();
    const double score = dir.dot(g);
    if (score > best_score) {
      best_score = score;
      best = a;
    }
  }
  return best_score > 0.0 ? best : static_cast<int>(Action::stay);
}

int RandomPlanner::act(const PlannerInput& in) {
  const std::vector<int> v = valid_actions(in.grid, in.formation, in.centre);
  std::uniform_int_distribution<size_t> pick(0, v.size() - 1);
  return v[pick(rng_)];
}

const std::vector<std::string>& baseline_planner_names() {
  static const std::vector<std::string> names = {"lawnmower", "gradient", "random"};
  return names;
}

std::unique_ptr<Planner> make_baseline_planner(const std::string& name, std::uint64_t seed) {
  if (name == "lawnmower") return std::make_unique<LawnmowerPlanner>();
  if (name == "gradient") return std::make_unique<GradientPlanner>();
  if (name == "random") return std::make_unique<RandomPlanner>(seed);
  std::string known = "dqn, dqn-only";
  for (const auto& n : baseline_planner_names()) known += (known.empty() ? "" : ", ") + n;
  throw UsageError("--planner: unknown planner '" + name + "' (known: " + known + ")");
}

}  // namespace adfield
