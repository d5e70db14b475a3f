#pragma once
// The solver's semi-discrete operator (lib/field/solver.hpp: 5-point Laplacian, central gradient,
// z = 0 on the boundary ring), propagated exactly in time. On the interior cells Z (rows-2 x
// cols-2) the operator splits into a row part and a column part that commute:
//   dZ/dt = Lr Z + Z Lc^T,   so   Z(t + ts) = Ar Z(t) Ac^T,  Ar = exp(ts Lr), Ac = exp(ts Lc).
// The propagator over n steps is the Kronecker product Ar^n (x) Ac^n; its adjoint is
// Z -> (Ar^n)^T Z Ac^n. docs/recon.md compares it with the solver's SSP-RK3 frames; the tests
// check expm against Eigen's MatrixFunctions.
#include <Eigen/Core>

#include "field/types.hpp"

namespace adfield {

/// ts L of one axis: n interior cells, the operator's three constant diagonals.
struct AxisTridiagonal {
  int n;
  double lower, diag, upper;
};

class Propagator {
 public:
  /// Throws ParameterError on an invalid grid, parameters or ts.
  Propagator(const Grid& grid, const FieldParams& params, double ts);

  /// The 1-D operators on the interior rows (rows-2 square) and columns (cols-2 square).
  static Eigen::MatrixXd row_operator(const Grid& g, const FieldParams& p);
  static Eigen::MatrixXd col_operator(const Grid& g, const FieldParams& p);

  /// exp(ts Lr) and exp(ts Lc) on their own: Lr depends on theta and v_x only, Lc on theta and
  /// v_y only; the same matrices, bit for bit, as a Propagator's. Throw as the constructor does.
  static Eigen::MatrixXd row_step(const Grid& g, const FieldParams& p, double ts);
  static Eigen::MatrixXd col_step(const Grid& g, const FieldParams& p, double ts);

  /// ts Lr (rows) or ts Lc: what row_step / col_step exponentiate. Throws as the constructor does.
  static AxisTridiagonal axis_operator(const Grid& g, const FieldParams& p, double ts, bool rows);

  const Eigen::MatrixXd& row_step() const { return ar_; }  ///< exp(ts Lr)
  const Eigen::MatrixXd& col_step() const { return ac_; }  ///< exp(ts Lc)
  /// Ar^n and Ac^n by repeated squaring (n >= 0).
  Eigen::MatrixXd row_power(int n) const;
  Eigen::MatrixXd col_power(int n) const;

  /// z(n steps later): interior Ar^n Z Ac^nT, boundary ring zero (the ring of z is ignored).
  Frame forward(const Frame& z, int n) const;
  /// The adjoint of forward(., n) in the Euclidean inner product over all cells.
  Frame adjoint(const Frame& z, int n) const;

  const Grid& grid() const { return grid_; }
  const FieldParams& params() const { return params_; }

 private:
  Grid grid_;
  FieldParams params_;
  double ts_;
  Eigen::MatrixXd ar_, ac_;
};

/// exp(a): scaling and squaring with the degree-13 Pade approximant (Higham 2005).
Eigen::MatrixXd expm(const Eigen::MatrixXd& a);
/// exp(T) of the n x n tridiagonal Toeplitz T (lower, diag, upper on its three diagonals):
/// scaling and squaring around a Taylor series whose products use the three diagonals; what
/// the propagator uses (an order of magnitude fewer flops than expm on the dense matrix).
Eigen::MatrixXd expm_tridiagonal(int n, double lower, double diag, double upper);
/// A^n by repeated squaring.
Eigen::MatrixXd matrix_power(const Eigen::MatrixXd& a, int n);

}  // namespace adfield
