#include "recon/propagator.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include "common/errors.hpp"
#include "recon/dense.hpp"

namespace adfield {

namespace {
// Tridiagonal 1-D part of the solver's stencil (solver.cpp): the centre carries -2d of the
// 5-point Laplacian's -4d; "lower" multiplies the neighbour at index - 1, "upper" at index + 1.
Eigen::MatrixXd tridiagonal(int n, double d, double a) {
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    L(i, i) = -2.0 * d;
    if (i > 0) L(i, i - 1) = d + a;      // -v dz/dx: z[i-1] gains +v/(2dx)
    if (i + 1 < n) L(i, i + 1) = d - a;  // z[i+1] gains -v/(2dx)
  }
  return L;
}
}  // namespace

Eigen::MatrixXd Propagator::row_operator(const Grid& g, const FieldParams& p) {
  return tridiagonal(g.rows - 2, p.theta / (g.dx * g.dx), p.v.x() / (2.0 * g.dx));
}

Eigen::MatrixXd Propagator::col_operator(const Grid& g, const FieldParams& p) {
  return tridiagonal(g.cols - 2, p.theta / (g.dx * g.dx), p.v.y() / (2.0 * g.dx));
}

Propagator::Propagator(const Grid& grid, const FieldParams& params, double ts)
    : grid_(grid), params_(params), ts_(ts) {
  grid.validate("Propagator");
  params.validate("Propagator");
  require_finite_positive("Propagator", "ts", ts);
  ar_ = (ts * row_operator(grid, params)).exp();
  ac_ = (ts * col_operator(grid, params)).exp();
}

Eigen::MatrixXd matrix_power(const Eigen::MatrixXd& a, int n) {
  Eigen::MatrixXd result = Eigen::MatrixXd::Identity(a.rows(), a.cols());
  Eigen::MatrixXd base = a, tmp(a.rows(), a.cols());
  bool identity = true;
  while (n > 0) {
    if (n & 1) {
      if (identity) {
        result = base;
        identity = false;
      } else {
        dense::gemm(false, false, 1.0, result, base, 0.0, tmp);
        result.swap(tmp);
      }
    }
    n >>= 1;
    if (n > 0) {
      dense::gemm(false, false, 1.0, base, base, 0.0, tmp);
      base.swap(tmp);
    }
  }
  return result;
}

Eigen::MatrixXd Propagator::row_power(int n) const { return matrix_power(ar_, n); }
Eigen::MatrixXd Propagator::col_power(int n) const { return matrix_power(ac_, n); }

Frame Propagator::forward(const Frame& z, int n) const {
  const int R = grid_.rows, C = grid_.cols;
  const Eigen::MatrixXd inner = z.block(1, 1, R - 2, C - 2).matrix();
  const Eigen::MatrixXd out = row_power(n) * inner * col_power(n).transpose();
  Frame f = Frame::Zero(R, C);
  f.block(1, 1, R - 2, C - 2) = out.array();
  return f;
}

Frame Propagator::adjoint(const Frame& z, int n) const {
  const int R = grid_.rows, C = grid_.cols;
  const Eigen::MatrixXd inner = z.block(1, 1, R - 2, C - 2).matrix();
  const Eigen::MatrixXd out = row_power(n).transpose() * inner * col_power(n);
  Frame f = Frame::Zero(R, C);
  f.block(1, 1, R - 2, C - 2) = out.array();
  return f;
}

}  // namespace adfield
