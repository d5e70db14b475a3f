#include "field/solver.hpp"

#include <cmath>
#include <string>

#include "common/errors.hpp"

namespace adfield {

namespace {
// Linear stability of 3-stage RK3: the real axis up to -2.5127 and the imaginary axis up to
// +-sqrt(3). Diffusion eigenvalues lie in [-8 theta/dx^2, 0]; central advection ones on
// i*[-(|vx|+|vy|)/dx, (|vx|+|vy|)/dx]. Requiring dt * (rate_d/2.51 + rate_a/1.73) <= 1 keeps every
// eigenvalue in the diamond spanned by those axis limits, which lies inside the RK3 region.
constexpr double kRealLimit = 2.51;
constexpr double kImagLimit = 1.73;
constexpr double kSafety = 0.9;
}  // namespace

void apply_dirichlet(Frame& z) {
  z.row(0).setZero();
  z.row(z.rows() - 1).setZero();
  z.col(0).setZero();
  z.col(z.cols() - 1).setZero();
}

double Solver::stable_dt(const Grid& grid, const FieldParams& params) {
  const double rate_d = 8.0 * params.theta / (grid.dx * grid.dx);
  const double rate_a = (std::abs(params.v.x()) + std::abs(params.v.y())) / grid.dx;
  const double rate = rate_d / kRealLimit + rate_a / kImagLimit;
  return rate > 0.0 ? 1.0 / rate : INFINITY;
}

Solver::Solver(const Grid& grid, const FieldParams& params, double ts, int max_substeps)
    : grid_(grid), params_(params), ts_(ts) {
  grid.validate("Solver");
  params.validate("Solver");
  require_finite_positive("Solver", "ts", ts);
  const double dt_max = kSafety * stable_dt(grid, params);
  const double n = std::ceil(ts / dt_max);
  if (!(n <= max_substeps))
    throw ParameterError("theta, v, dx, ts: theta=" + fmt_num(params.theta) + ", |v|=" + fmt_num(params.v.norm()) +
                         ", dx=" + fmt_num(grid.dx) + " would need " + fmt_num(n) +
                         " sub-steps per step of ts=" + fmt_num(ts) + " (limit " + std::to_string(max_substeps) +
                         "): lower theta, |v| or ts, or use coarser cells");
  substeps_ = std::max(1, static_cast<int>(n));
  dt_ = ts / substeps_;

  const double d = params.theta / (grid.dx * grid.dx);
  const double ax = params.v.x() / (2.0 * grid.dx);
  const double ay = params.v.y() / (2.0 * grid.dx);
  // -vx dz/dx with dz/dx ~ (z[r+1]-z[r-1])/(2dx): z[r-1] gains +ax, z[r+1] gains -ax.
  cN_ = d + ax;
  cS_ = d - ax;
  cW_ = d + ay;
  cE_ = d - ay;
  cC_ = -4.0 * d;
  k_ = Frame::Zero(grid.rows, grid.cols);
  tmp_ = Frame::Zero(grid.rows, grid.cols);
}

namespace {
// One RK stage on one interior row r: out[r] = a * base[r] + b * (u[r] + h (L u)[r]), L the
// 5-point stencil. The caller folds b, h and the stencil into w = {N, S, W, E, centre}:
// out = a * base + wN uN + wS uS + wW uW + wE uE + wC u. base and out may be the same array.
__attribute__((target_clones("avx2", "default"))) void stage_row(const double* base, const double* __restrict u,
                                                                 double* out, int r, int C, double a,
                                                                 const double* __restrict w) {
  const double cN = w[0], cS = w[1], cW = w[2], cE = w[3], cC = w[4];
  const double* up = u + (r - 1) * C;
  const double* mid = u + r * C;
  const double* dn = u + (r + 1) * C;
  const double* bs = base + r * C;
  double* o = out + r * C;
  for (int c = 1; c < C - 1; ++c)
    o[c] = a * bs[c] + (cN * up[c] + cS * dn[c] + cW * mid[c - 1] + cE * mid[c + 1] + cC * mid[c]);
}
}  // namespace

void Solver::step(Frame& z) {
  if (z.rows() != grid_.rows || z.cols() != grid_.cols)
    throw ParameterError("Solver::step: frame is " + std::to_string(z.rows()) + "x" + std::to_string(z.cols()) +
                         ", grid is " + std::to_string(grid_.rows) + "x" + std::to_string(grid_.cols));
  apply_dirichlet(z);
  // The boundary rings of k_ and tmp_ are never written, so they stay zero.
  const int R = grid_.rows, C = grid_.cols;
  const double h = dt_;
  // Stage weights b * (I + h L) for b = 1, 1/4, 2/3.
  double w1[5], w2[5], w3[5];
  const double base_w[5] = {cN_, cS_, cW_, cE_, cC_};
  for (int i = 0; i < 5; ++i) {
    const double hl = h * base_w[i] + (i == 4 ? 1.0 : 0.0);
    w1[i] = hl;
    w2[i] = 0.25 * hl;
    w3[i] = (2.0 / 3.0) * hl;
  }
  double* u = z.data();
  double* u1 = k_.data();
  double* u2 = tmp_.data();
  for (int s = 0; s < substeps_; ++s) {
    // Shu-Osher SSP-RK3: u1 = u + h L u; u2 = 3/4 u + 1/4 (u1 + h L u1); u <- 1/3 u + 2/3 (u2 + h L u2).
    // The three stages run as a wavefront two rows apart, so each row's stages reuse rows still
    // in L1 cache: row i of u1 needs old u rows i-1..i+1, which are overwritten only two rows later.
    for (int i = 1; i < R + 1; ++i) {
      if (i <= R - 2) stage_row(u, u, u1, i, C, 0.0, w1);
      if (i - 1 >= 1 && i - 1 <= R - 2) stage_row(u, u1, u2, i - 1, C, 0.75, w2);
      if (i - 2 >= 1) stage_row(u, u2, u, i - 2, C, 1.0 / 3.0, w3);
    }
  }
}

}  // namespace adfield
