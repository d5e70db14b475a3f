#pragma once
// How the formation moves between decision steps and where it believes it is. The low-fidelity
// grid (GridMobility) puts the robots exactly on their cells; the high-fidelity simulator
// (lib/hifi) drives differential-drive robots and localises them by ICP. The episode loop senses
// the field at the true positions and feeds the estimated ones to the filter, the map and the
// planner.
#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "sensing/formation.hpp"

namespace adfield {

/// Full poses, for simulators that have them (metres and radians on the map frame).
struct RobotPoses {
  std::array<std::array<double, 3>, 4> truth{}, odometry{}, localized{};
  std::array<int, 4> status{};  ///< the localiser's status at the step's last scan (IcpStatus)
};

/// Where the four robots are, in cells (row, col; fractional off the grid's cells), in the order
/// of robot_cells.
struct FormationFix {
  std::array<Vec2, 4> truth{}, estimate{};
  std::optional<RobotPoses> poses;
};

class Mobility {
 public:
  virtual ~Mobility() = default;
  /// The formation centred at start at step 0; throws ParameterError when it cannot stand there.
  virtual FormationFix place(Cell start) = 0;
  /// Moves for one decision step towards the formation centred at goal; where it is at the end.
  virtual FormationFix move(Cell goal) = 0;
  /// Why the formation cannot be sent to goal (e.g. a wall), or empty.
  virtual std::string blocked(Cell /*goal*/) const { return {}; }
};

/// The low-fidelity grid: every robot exactly on its cell, at once.
class GridMobility : public Mobility {
 public:
  explicit GridMobility(const FormationParams& f) : f_(f) {}
  FormationFix place(Cell start) override { return at(start); }
  FormationFix move(Cell goal) override { return at(goal); }

 private:
  FormationFix at(Cell c) const {
    FormationFix fix;
    const auto cells = robot_cells(f_, c);
    for (size_t i = 0; i < 4; ++i) fix.truth[i] = fix.estimate[i] = Vec2(cells[i].row, cells[i].col);
    return fix;
  }
  FormationParams f_;
};

/// The centre of the four positions (their mean), in cells.
inline Vec2 formation_centre(const std::array<Vec2, 4>& pos) { return 0.25 * (pos[0] + pos[1] + pos[2] + pos[3]); }
/// The cell nearest to a position in cells.
inline Cell nearest_cell(const Vec2& p) {
  return Cell{static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))};
}

}  // namespace adfield
