#include "recon/propagator.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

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

Eigen::MatrixXd expm_tridiagonal(int n, double lower, double diag, double upper) {
  // exp(T) = exp(T / 2^s)^(2^s) with ||T / 2^s||_1 <= 1, the inner exponential by its Taylor
  // series to degree 20 (remainder < 1 / 21! ~ 2e-20 relative), in Horner form
  // E <- I + X E / p, each product X E three shifted rows (3 n^2 flops, not 2 n^3).
  const double norm1 = std::abs(lower) + std::abs(diag) + std::abs(upper);
  const int s = norm1 > 1.0 ? static_cast<int>(std::ceil(std::log2(norm1))) : 0;
  const double scale = std::ldexp(1.0, -s);
  const double lo = lower * scale, di = diag * scale, up = upper * scale;
  constexpr int kDegree = 20;
  // After t Horner steps E is banded, |i - j| <= t (the identity widened by one diagonal a step),
  // so each step touches only the next band: the same products, in the same order, as on the
  // whole matrix, whose other entries stay zero.
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(n, n), XE = Eigen::MatrixXd::Zero(n, n);
  for (int p = kDegree, w = 1; p >= 1; --p, ++w) {
    const double f = 1.0 / p;
    const double cd = di * f, cl = lo * f, cu = up * f;
    for (int j = 0; j < n; ++j) {
      const int i0 = std::max(0, j - w), i1 = std::min(n - 1, j + w);
      const double* e = E.col(j).data();
      double* x = XE.col(j).data();
      for (int i = i0; i <= i1; ++i) {
        double v = cd * e[i];
        if (i > 0) v += cl * e[i - 1];
        if (i + 1 < n) v += cu * e[i + 1];
        x[i] = v;
      }
      x[j] += 1.0;
    }
    E.swap(XE);
  }
  for (int i = 0; i < s; ++i) {
    dense::gemm(false, false, 1.0, E, E, 0.0, XE);
    E.swap(XE);
  }
  return E;
}

Eigen::MatrixXd expm(const Eigen::MatrixXd& a) {
  // Scaling and squaring with the degree-13 Pade approximant (Higham 2005, Alg. 2.3 at its
  // highest degree), products through OpenBLAS.
  static constexpr double b[14] = {64764752532480000.0,
                                   32382376266240000.0,
                                   7771770303897600.0,
                                   1187353796428800.0,
                                   129060195264000.0,
                                   10559470521600.0,
                                   670442572800.0,
                                   33522128640.0,
                                   1323241920.0,
                                   40840800.0,
                                   960960.0,
                                   16380.0,
                                   182.0,
                                   1.0};
  constexpr double theta13 = 5.371920351148152;
  const Eigen::Index n = a.rows();
  const double norm1 = a.cwiseAbs().colwise().sum().maxCoeff();
  const int s = norm1 > theta13 ? static_cast<int>(std::ceil(std::log2(norm1 / theta13))) : 0;
  const Eigen::MatrixXd A = a / std::ldexp(1.0, s);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd A2(n, n), A4(n, n), A6(n, n), T(n, n), U(n, n), V(n, n);
  dense::gemm(false, false, 1.0, A, A, 0.0, A2);
  dense::gemm(false, false, 1.0, A2, A2, 0.0, A4);
  dense::gemm(false, false, 1.0, A4, A2, 0.0, A6);
  const Eigen::MatrixXd inner_u = b[13] * A6 + b[11] * A4 + b[9] * A2;
  dense::gemm(false, false, 1.0, A6, inner_u, 0.0, T);
  T += b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I;
  dense::gemm(false, false, 1.0, A, T, 0.0, U);
  const Eigen::MatrixXd inner_v = b[12] * A6 + b[10] * A4 + b[8] * A2;
  dense::gemm(false, false, 1.0, A6, inner_v, 0.0, V);
  V += b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I;
  Eigen::MatrixXd R = Eigen::PartialPivLU<Eigen::MatrixXd>(V - U).solve(V + U);
  for (int i = 0; i < s; ++i) {
    dense::gemm(false, false, 1.0, R, R, 0.0, T);
    R.swap(T);
  }
  return R;
}

Eigen::MatrixXd Propagator::row_operator(const Grid& g, const FieldParams& p) {
  return tridiagonal(g.rows - 2, p.theta / (g.dx * g.dx), p.v.x() / (2.0 * g.dx));
}

Eigen::MatrixXd Propagator::col_operator(const Grid& g, const FieldParams& p) {
  return tridiagonal(g.cols - 2, p.theta / (g.dx * g.dx), p.v.y() / (2.0 * g.dx));
}

namespace {
// ts L of one axis (the matrices tridiagonal() builds): n interior cells, velocity component v
// along the axis.
AxisTridiagonal axis_tridiagonal(int n, double theta, double v, double dx, double ts) {
  const double d = ts * theta / (dx * dx), a = ts * v / (2.0 * dx);
  return AxisTridiagonal{n, d + a, -2.0 * d, d - a};
}

Eigen::MatrixXd axis_step(int n, double theta, double v, double dx, double ts) {
  const AxisTridiagonal t = axis_tridiagonal(n, theta, v, dx, ts);
  return expm_tridiagonal(t.n, t.lower, t.diag, t.upper);
}

void check(const Grid& grid, const FieldParams& params, double ts) {
  grid.validate("Propagator");
  params.validate("Propagator");
  require_finite_positive("Propagator", "ts", ts);
}
}  // namespace

Propagator::Propagator(const Grid& grid, const FieldParams& params, double ts) : grid_(grid), params_(params), ts_(ts) {
  check(grid, params, ts);
  ar_ = axis_step(grid.rows - 2, params.theta, params.v.x(), grid.dx, ts);
  ac_ = axis_step(grid.cols - 2, params.theta, params.v.y(), grid.dx, ts);
}

Eigen::MatrixXd Propagator::row_step(const Grid& g, const FieldParams& p, double ts) {
  check(g, p, ts);
  return axis_step(g.rows - 2, p.theta, p.v.x(), g.dx, ts);
}

Eigen::MatrixXd Propagator::col_step(const Grid& g, const FieldParams& p, double ts) {
  check(g, p, ts);
  return axis_step(g.cols - 2, p.theta, p.v.y(), g.dx, ts);
}

AxisTridiagonal Propagator::axis_operator(const Grid& g, const FieldParams& p, double ts, bool rows) {
  check(g, p, ts);
  return rows ? axis_tridiagonal(g.rows - 2, p.theta, p.v.x(), g.dx, ts)
              : axis_tridiagonal(g.cols - 2, p.theta, p.v.y(), g.dx, ts);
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
