#pragma once
// Explicit solver for dz/dt = theta lap(z) - v . grad(z) with z = 0 on the boundary ring of cells.
// Space: second-order central differences (5-point Laplacian, central gradient).
// Time: three-stage third-order Runge-Kutta, sub-stepped so that every user step ts stays inside
// the scheme's stability region (docs/model.md gives the bound).
#include "field/types.hpp"

namespace adfield {

class Solver {
 public:
  /// Prepares the stencil and the sub-step count for one step of length ts.
  /// Throws ParameterError on invalid grid/params/ts, or when the step would need more than
  /// max_substeps sub-steps (an unreasonable parameter set rather than an unstable one).
  Solver(const Grid& grid, const FieldParams& params, double ts, int max_substeps = 1000000);

  /// Advances z (rows x cols) by one step ts in place. The boundary ring is set to zero.
  void step(Frame& z);

  int substeps() const { return substeps_; }
  double substep_dt() const { return dt_; }
  const Grid& grid() const { return grid_; }
  const FieldParams& params() const { return params_; }
  double ts() const { return ts_; }

  /// Largest stable sub-step for the given grid and parameters (before the safety factor).
  static double stable_dt(const Grid& grid, const FieldParams& params);

 private:
  Grid grid_;
  FieldParams params_;
  double ts_;
  double dt_;
  int substeps_;
  // Stencil weights: L z = cN z[r-1] + cS z[r+1] + cW z[c-1] + cE z[c+1] + cC z.
  double cN_, cS_, cW_, cE_, cC_;
  Frame k_, tmp_;
};

/// Zeroes the boundary ring (row 0, row rows-1, col 0, col cols-1): the Dirichlet condition.
void apply_dirichlet(Frame& z);

}  // namespace adfield
