#pragma once
// The square formation: four robots at the corners (+-h, +-h) cells of the centre; the view
// scope is the (2h+1) x (2h+1) square of cells they span.
#include <array>
#include <cstdint>
#include <random>
#include <string>

#include "field/types.hpp"

namespace adfield {

/// A cell index (row, col).
struct Cell {
  int row = 0;
  int col = 0;
  bool operator==(const Cell& o) const { return row == o.row && col == o.col; }
  bool operator!=(const Cell& o) const { return !(*this == o); }
};

/// The nine low-fidelity actions; each moves the centre by at most one cell per axis.
enum class Action : int { stay = 0, up, down, left, right, up_left, up_right, down_left, down_right };
inline constexpr int kNumActions = 9;
/// Row/col displacement of an action ("up" is row - 1, drawn towards the top of the figures).
Cell action_delta(int action);
/// Name of an action ("stay", "up", ...).
const char* action_name(int action);

struct FormationParams {
  int h_cells = 5;  ///< half side of the square, cells

  void validate(const char* where) const;
  int view_size() const { return 2 * h_cells + 1; }
};

/// Robot cells in a fixed order: 0 (-h,-h), 1 (-h,+h), 2 (+h,-h), 3 (+h,+h) as (row, col) offsets.
std::array<Cell, 4> robot_cells(const FormationParams& f, Cell centre);
/// Robot offsets from the centre in length units, same order as robot_cells.
std::array<Vec2, 4> robot_offsets(const FormationParams& f, double dx);
/// Sum of a frame over the view scope of the formation centred at c (the training reward's sum).
template <typename Frame2D>
double view_sum(const Frame2D& z, const FormationParams& f, Cell c) {
  const int h = f.h_cells, n = f.view_size();
  return z.block(c.row - h, c.col - h, n, n).sum();
}
/// True when every robot is on the grid (0 <= row < rows, 0 <= col < cols).
bool formation_inside(const Grid& g, const FormationParams& f, Cell centre);

/// Noisy point measurements p_i = z(r_i) + n_i, n_i ~ N(0, sigma^2) i.i.d., seeded.
class Sensor {
 public:
  Sensor(double sigma, std::uint64_t seed);
  std::array<double, 4> measure(const Eigen::Ref<const Frame>& z, const std::array<Cell, 4>& robots);
  /// The same at positions in cells (row, col), read bilinearly between cell centres (exactly
  /// the cell's value at a whole position, so that it equals measure() on the grid). Off the grid
  /// a robot reads the nearest edge cell (the boundary ring, 0).
  std::array<double, 4> measure_at(const Eigen::Ref<const Frame>& z, const std::array<Vec2, 4>& positions);
  double sigma() const { return sigma_; }
  /// Generator state as text (engine and distribution), for checkpoints.
  std::string state() const;
  void set_state(const std::string& s);

 private:
  double sigma_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

}  // namespace adfield
