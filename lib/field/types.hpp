#pragma once
// Domain types of the field module. Axis convention (docs/model.md): x is the first array axis
// (row), y the second (column); a position (x, y) in length units is (row*dx, col*dx).
#include <Eigen/Core>

namespace adfield {

/// One 2-D frame z[row][col], row-major as stored in the HDF5 files.
using Frame = Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// A position or a vector in length units, [x (along rows), y (along columns)].
using Vec2 = Eigen::Vector2d;

/// The simulation grid: rows x cols square cells of size dx (length units per cell).
struct Grid {
  int rows = 100;
  int cols = 100;
  double dx = 0.8;

  /// Throws ParameterError unless rows, cols >= 3 and dx > 0 is finite.
  void validate(const char* where) const;
  bool same_as(const Grid& o) const { return rows == o.rows && cols == o.cols && dx == o.dx; }
};

/// PDE parameters: dz/dt = theta * lap(z) - v . grad(z), transport along +v.
struct FieldParams {
  double theta = 1.0;       ///< diffusion coefficient, length^2 / time
  Vec2 v = Vec2(0.0, 0.0);  ///< drift [vx (rows), vy (cols)], length / time

  /// Throws ParameterError unless theta >= 0 and v are finite.
  void validate(const char* where) const;
};

}  // namespace adfield
