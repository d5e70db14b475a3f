// The moving-frame space-time fit (estimators.hpp). For a polynomial F the heat semigroup is a
// finite sum, exp(k lap) F = sum_n k^n / n! lap^n F, so z(r, tau) = exp(theta tau lap) F(r - r0 - v tau)
// solves dz/dt = theta lap z - v.grad z exactly; z is linear in F's coefficients and nonlinear
// in (theta, v) only.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "common/errors.hpp"
#include "estimation/estimators.hpp"

namespace adfield {

namespace {

struct Term {
  double coef;
  int a, b;
};

/// For each monomial x^a y^b (a + b <= degree): lap^n of it, n = 0, 1, ..., as flat lists of
/// terms: monomial j's power n holds terms[first[j] + n] .. terms[first[j] + n + 1] - 1 (so a
/// row of the design matrix reads one contiguous array).
struct HeatBasis {
  std::vector<Term> terms;
  std::vector<int> start;  // [power slot] -> first term; slots of monomial j: first[j] .. first[j+1]-1
  std::vector<int> first;  // [monomial] -> first power slot
  int max_power = 0;

  explicit HeatBasis(int degree) {
    std::vector<std::array<int, 2>> monomials;
    for (int d = 0; d <= degree; ++d)
      for (int a = d; a >= 0; --a) monomials.push_back({a, d - a});
    for (const auto& m : monomials) {
      first.push_back(static_cast<int>(start.size()));
      std::vector<Term> power{Term{1.0, m[0], m[1]}};
      int n = 0;
      while (!power.empty()) {
        start.push_back(static_cast<int>(terms.size()));
        terms.insert(terms.end(), power.begin(), power.end());
        std::vector<Term> next;
        for (const Term& t : power) {
          if (t.a >= 2) next.push_back(Term{t.coef * t.a * (t.a - 1), t.a - 2, t.b});
          if (t.b >= 2) next.push_back(Term{t.coef * t.b * (t.b - 1), t.a, t.b - 2});
        }
        power = std::move(next);
        max_power = std::max(max_power, n++);
      }
    }
    first.push_back(static_cast<int>(start.size()));
    start.push_back(static_cast<int>(terms.size()));
  }
  int size() const { return static_cast<int>(first.size()) - 1; }
};

const HeatBasis& basis(int degree) {
  static const std::array<HeatBasis, 7> b = {HeatBasis(0), HeatBasis(1), HeatBasis(2), HeatBasis(3),
                                             HeatBasis(4), HeatBasis(5), HeatBasis(6)};
  return b[static_cast<size_t>(degree)];
}

/// The measurements of a window as points in space and time, centred for conditioning.
struct Samples {
  std::vector<Vec2> r;      // robot positions relative to the window's mean centre, length
  std::vector<double> tau;  // time relative to the window's middle
  Eigen::VectorXd y;
};

Samples gather(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx) {
  const auto off = robot_offsets(f, dx);
  Vec2 mean = Vec2::Zero();
  for (int k = k0; k <= k1; ++k) mean += t.centre[static_cast<size_t>(k)] / (k1 - k0 + 1);
  Samples s;
  const int n = 4 * (k1 - k0 + 1);
  s.y.resize(n);
  int row = 0;
  for (int k = k0; k <= k1; ++k)
    for (int i = 0; i < 4; ++i) {
      s.r.push_back(t.centre[static_cast<size_t>(k)] + off[static_cast<size_t>(i)] - mean);
      s.tau.push_back((k - 0.5 * (k0 + k1)) * ts);
      s.y(row++) = t.measurements[static_cast<size_t>(k)][static_cast<size_t>(i)];
    }
  return s;
}

/// The columns of the design matrix, one point per lane: column j (monomial j) is
/// sum over its powers n of kappa^n / n! (lap^n x^a y^b)(u). Each element is the same sum in the
/// same order as a row-by-row evaluation would give (no fused multiply-add in either clone), so
/// the clones agree to the bit; the point loops are the ones the compiler can vectorise.
__attribute__((target_clones("avx2", "default"))) void design_columns(const double* __restrict ux,
                                                                      const double* __restrict uy,
                                                                      const double* __restrict kappa, int n,
                                                                      const HeatBasis& hb, double* __restrict px,
                                                                      double* __restrict py, double* __restrict kn,
                                                                      double* __restrict term, double* __restrict A) {
  // px[d * n + i] = ux_i^d, py likewise; kn[p * n + i] = kappa_i^p / p! by the recurrence.
  for (int i = 0; i < n; ++i) px[i] = py[i] = kn[i] = 1.0;
  for (int d = 1; d < 8; ++d)
    for (int i = 0; i < n; ++i)
      px[d * n + i] = px[(d - 1) * n + i] * ux[i], py[d * n + i] = py[(d - 1) * n + i] * uy[i];
  for (int p = 1; p <= hb.max_power; ++p) {
    const double pd = static_cast<double>(p);
    for (int i = 0; i < n; ++i) kn[p * n + i] = kn[(p - 1) * n + i] * (kappa[i] / pd);
  }
  const int m = hb.size();
  for (int j = 0; j < m; ++j) {
    double* col = A + static_cast<std::ptrdiff_t>(j) * n;
    for (int i = 0; i < n; ++i) col[i] = 0.0;
    const int s0 = hb.first[static_cast<size_t>(j)], s1 = hb.first[static_cast<size_t>(j + 1)];
    for (int slot = s0; slot < s1; ++slot) {
      // The slot's first term starts the sum (0 + x is x but for the sign of a zero, which an
      // addition to the column, itself started at +0, cannot see).
      const int t0 = hb.start[static_cast<size_t>(slot)], t1 = hb.start[static_cast<size_t>(slot + 1)];
      for (int t = t0; t < t1; ++t) {
        const Term& q = hb.terms[static_cast<size_t>(t)];
        const double* xa = px + q.a * n;
        const double* yb = py + q.b * n;
        if (t == t0)
          for (int i = 0; i < n; ++i) term[i] = q.coef * xa[i] * yb[i];
        else
          for (int i = 0; i < n; ++i) term[i] += q.coef * xa[i] * yb[i];
      }
      const double* kp = kn + (slot - s0) * n;
      for (int i = 0; i < n; ++i) col[i] += kp[i] * term[i];
    }
  }
}

/// The design matrix's derivatives in kappa and u, column by column: with T_n = lap^n x^a y^b
/// at u and kn_n = kappa^n / n!, dA/dkappa = sum_n kn_{n-1} T_n and dA/du_x = sum_n kn_n dT_n/du_x
/// (likewise u_y). px, py, kn as design_columns left them; t, tx, ty are scratch of n.
__attribute__((target_clones("avx2", "default"))) void design_derivatives(
    int n, const HeatBasis& hb, const double* __restrict px, const double* __restrict py, const double* __restrict kn,
    double* __restrict t, double* __restrict tx, double* __restrict ty, double* __restrict dk, double* __restrict dux,
    double* __restrict duy) {
  const int m = hb.size();
  for (int j = 0; j < m; ++j) {
    double* ck = dk + static_cast<std::ptrdiff_t>(j) * n;
    double* cx = dux + static_cast<std::ptrdiff_t>(j) * n;
    double* cy = duy + static_cast<std::ptrdiff_t>(j) * n;
    for (int i = 0; i < n; ++i) ck[i] = cx[i] = cy[i] = 0.0;
    const int s0 = hb.first[static_cast<size_t>(j)], s1 = hb.first[static_cast<size_t>(j + 1)];
    for (int slot = s0; slot < s1; ++slot) {
      for (int i = 0; i < n; ++i) t[i] = tx[i] = ty[i] = 0.0;
      for (int q = hb.start[static_cast<size_t>(slot)]; q < hb.start[static_cast<size_t>(slot + 1)]; ++q) {
        const Term& term = hb.terms[static_cast<size_t>(q)];
        const double* xa = px + term.a * n;
        const double* yb = py + term.b * n;
        for (int i = 0; i < n; ++i) t[i] += term.coef * xa[i] * yb[i];
        if (term.a > 0) {
          const double* xa1 = px + (term.a - 1) * n;
          const double ca = term.coef * term.a;
          for (int i = 0; i < n; ++i) tx[i] += ca * xa1[i] * yb[i];
        }
        if (term.b > 0) {
          const double* yb1 = py + (term.b - 1) * n;
          const double cb = term.coef * term.b;
          for (int i = 0; i < n; ++i) ty[i] += cb * xa[i] * yb1[i];
        }
      }
      const int pw = slot - s0;
      const double* kp = kn + pw * n;
      if (pw > 0) {
        const double* kp1 = kn + (pw - 1) * n;
        for (int i = 0; i < n; ++i) ck[i] += kp1[i] * t[i];
      }
      for (int i = 0; i < n; ++i) cx[i] += kp[i] * tx[i], cy[i] += kp[i] * ty[i];
    }
  }
}

/// Residual vector of the best F at (theta, v), and with jac its Jacobian in (theta, v_x, v_y) by
/// variable projection: with M = A^T A (+ the ridge, held fixed) and c = M^-1 A^T y, r = y - A c
/// has dr = -(dA c + A M^-1 (dA^T r - A^T dA c)) (Golub and Pereyra's full derivative).
Eigen::VectorXd residuals(const Samples& s, const HeatBasis& hb, double scale, double theta, const Vec2& v,
                          Eigen::MatrixXd* jac = nullptr) {
  const int n = static_cast<int>(s.r.size()), m = hb.size();
  const double inv = 1.0 / scale;
  Eigen::VectorXd ux(n), uy(n), kappa(n), term(n);
  for (int i = 0; i < n; ++i) {
    const Vec2 u = (s.r[static_cast<size_t>(i)] - v * s.tau[static_cast<size_t>(i)]) * inv;
    ux(i) = u.x(), uy(i) = u.y();
    kappa(i) = theta * s.tau[static_cast<size_t>(i)] * inv * inv;
  }
  Eigen::MatrixXd px(n, 8), py(n, 8), kn(n, hb.max_power + 1), A(n, m);
  design_columns(ux.data(), uy.data(), kappa.data(), n, hb, px.data(), py.data(), kn.data(), term.data(), A.data());
  Eigen::MatrixXd AtA = A.transpose() * A;
  AtA.diagonal().array() += 1e-12 * AtA.diagonal().mean();
  const Eigen::LDLT<Eigen::MatrixXd> M(AtA);
  const Eigen::VectorXd c = M.solve(A.transpose() * s.y);
  Eigen::VectorXd r = s.y - A * c;
  if (jac) {
    // u = (r - v tau) / scale and kappa = theta tau / scale^2: the chain rule per point.
    Eigen::MatrixXd dk(n, m), dux(n, m), duy(n, m);
    Eigen::VectorXd tx(n), ty(n);
    design_derivatives(n, hb, px.data(), py.data(), kn.data(), term.data(), tx.data(), ty.data(), dk.data(), dux.data(),
                       duy.data());
    Eigen::VectorXd tau(n);
    for (int i = 0; i < n; ++i) tau(i) = s.tau[static_cast<size_t>(i)];
    const Eigen::VectorXd dkappa = tau * (inv * inv), du = -tau * inv;
    jac->resize(n, 3);
    const Eigen::MatrixXd* dA[3] = {&dk, &dux, &duy};
    const Eigen::VectorXd* chain[3] = {&dkappa, &du, &du};
    for (int k = 0; k < 3; ++k) {
      const Eigen::VectorXd dAc = chain[k]->cwiseProduct(*dA[k] * c);
      const Eigen::VectorXd dAr = dA[k]->transpose() * chain[k]->cwiseProduct(r);
      jac->col(k) = -(dAc + A * M.solve(dAr - A.transpose() * dAc));
    }
  }
  return r;
}

/// Nelder-Mead minimisation of f over 3 parameters.
template <typename F>
Eigen::Vector3d nelder_mead(F f, const Eigen::Vector3d& x0, const Eigen::Vector3d& step, int max_evals, double& fbest) {
  std::array<Eigen::Vector3d, 4> x;
  std::array<double, 4> fx{};
  x[0] = x0;
  for (int i = 0; i < 3; ++i) {
    x[static_cast<size_t>(i + 1)] = x0;
    x[static_cast<size_t>(i + 1)](i) += step(i);
  }
  for (size_t i = 0; i < 4; ++i) fx[i] = f(x[i]);
  int evals = 4;
  while (evals < max_evals) {
    std::array<size_t, 4> o{0, 1, 2, 3};
    std::sort(o.begin(), o.end(), [&](size_t a, size_t b) { return fx[a] < fx[b]; });
    const size_t best = o[0], worst = o[3], second = o[2];
    if (std::abs(fx[worst] - fx[best]) <= 1e-10 * (std::abs(fx[best]) + 1e-12) &&
        (x[worst] - x[best]).cwiseAbs().maxCoeff() < 1e-4)
      break;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < 4; ++i)
      if (i != worst) c += x[i] / 3.0;
    const Eigen::Vector3d xr = c + (c - x[worst]);
    const double fr = f(xr);
    ++evals;
    if (fr < fx[best]) {
      const Eigen::Vector3d xe = c + 2.0 * (c - x[worst]);
      const double fe = f(xe);
      ++evals;
      if (fe < fr)
        x[worst] = xe, fx[worst] = fe;
      else
        x[worst] = xr, fx[worst] = fr;
    } else if (fr < fx[second]) {
      x[worst] = xr, fx[worst] = fr;
    } else {
      const Eigen::Vector3d xc =
          fr < fx[worst] ? Eigen::Vector3d(c + 0.5 * (xr - c)) : Eigen::Vector3d(c + 0.5 * (x[worst] - c));
      const double fc = f(xc);
      ++evals;
      if (fc < std::min(fr, fx[worst])) {
        x[worst] = xc, fx[worst] = fc;
      } else {
        for (size_t i = 0; i < 4; ++i)
          if (i != best) x[i] = x[best] + 0.5 * (x[i] - x[best]), fx[i] = f(x[i]), ++evals;
      }
    }
  }
  size_t b = 0;
  for (size_t i = 1; i < 4; ++i)
    if (fx[i] < fx[b]) b = i;
  fbest = fx[b];
  return x[b];
}

}  // namespace

double spacetime_rss(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                     const EstimatorParams& p, double theta, const Vec2& v) {
  const Samples s = gather(t, k0, k1, ts, f, dx);
  return residuals(s, basis(p.degree), p.length_scale, theta, v).squaredNorm();
}

Eigen::VectorXd spacetime_residuals(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                                    const EstimatorParams& p, double theta, const Vec2& v, Eigen::MatrixXd* jacobian) {
  const Samples s = gather(t, k0, k1, ts, f, dx);
  return residuals(s, basis(p.degree), p.length_scale, theta, v, jacobian);
}

namespace {
// Levenberg-Marquardt from x, whose residual r, Jacobian J and cost f (big outside the bounds)
// are given: at most 30 steps of up to 10 trials each, the damping cut to 0.3x after a step that
// lowers the cost and raised 10x after one that does not; stops early once a step gains less
// than 1e-10 relative or moves less than 1e-7. x, f, r, J end as the best point's.
template <class Resid, class Inside>
void levenberg_marquardt(const Resid& resid, const Inside& inside, double big, Eigen::Vector3d& x, double& f,
                         Eigen::VectorXd& r, Eigen::MatrixXd& J) {
  double lambda = 1e-3;
  for (int it = 0; it < 30 && f < big; ++it) {
    const Eigen::Matrix3d JtJ = J.transpose() * J;
    const Eigen::Vector3d g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix3d A = JtJ;
      A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      const Eigen::Vector3d step = A.ldlt().solve(-g);
      const Eigen::Vector3d xn = x + step;
      // One evaluation per trial: its residual's squared norm is the cost, and the residual and
      // the Jacobian are kept when the step is.
      Eigen::VectorXd rn;
      Eigen::MatrixXd Jn;
      double fn = big;
      if (inside(xn)) rn = resid(xn, &Jn), fn = rn.squaredNorm();
      if (fn < f) {
        const double rel = (f - fn) / f;
        x = xn, f = fn, r = std::move(rn), J = std::move(Jn);
        lambda = std::max(lambda * 0.3, 1e-9);
        improved = true;
        if (rel < 1e-10 || step.cwiseAbs().maxCoeff() < 1e-7) it = 30;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
}

// The estimate at x (cost f, Jacobian J, dof degrees of freedom): its rms residual, v's standard
// error from the Gauss-Newton approximation J^T J / s^2, and the gate's verdict.
void judge(WindowEstimate& e, const Eigen::Vector3d& x, double f, const Eigen::MatrixXd& J, int dof, double sigma,
           const EstimatorParams& p) {
  e.theta = x(0);
  e.v = x.tail<2>();
  e.residual = std::sqrt(f / std::max(dof, 1));
  const Eigen::Matrix3d JtJ = J.transpose() * J;
  const Eigen::Matrix3d cov = e.residual * e.residual * JtJ.ldlt().solve(Eigen::Matrix3d::Identity());
  e.v_std = std::sqrt(std::max(cov(1, 1), cov(2, 2)));
  if (!std::isfinite(e.v_std)) e.v_std = INFINITY;
  const double max_res = std::max(p.max_residual * sigma, p.residual_floor);
  if (!(e.residual <= max_res))
    e.reason = "rms residual " + fmt_num(e.residual) + " above " + fmt_num(max_res);
  else if (v_std_ok(e, p) && within_bounds(e, p))
    e.accepted = true;
}
}  // namespace

WindowEstimate estimate_spacetime(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                                  double sigma, const EstimatorParams& p, double guess_theta, const Vec2& guess_v) {
  check_window(t, k0, k1, "estimate_spacetime");
  WindowEstimate e;
  e.method = Method::spacetime;
  e.made_at = k1;
  e.k1 = k1;
  e.k0 = std::max(0, k1 - p.fit_steps + 1);  // the last fit_steps steps, reaching before k0 if need be
  e.samples = e.k1 - e.k0 + 1;
  const HeatBasis& hb = basis(p.degree);
  if (e.samples < p.min_samples) {
    e.reason = "window of " + std::to_string(e.samples) + " steps, need " + std::to_string(p.min_samples);
    return e;
  }
  const Samples s = gather(t, e.k0, e.k1, ts, f, dx);
  const int n = static_cast<int>(s.r.size());
  const double big = 1e30;
  auto inside = [&](const Eigen::Vector3d& x) {
    return !(x(0) < 0.0 || x(0) > 2.0 * p.theta_max || x.tail<2>().norm() > 2.0 * p.v_max);
  };
  auto cost = [&](const Eigen::Vector3d& x) {
    return inside(x) ? residuals(s, hb, p.length_scale, x(0), x.tail<2>()).squaredNorm() : big;
  };
  // The search: Levenberg-Marquardt on the projected residual (its Jacobian by variable
  // projection) from the caller's guess; without one, a short Nelder-Mead search from a neutral
  // point first.
  auto resid = [&](const Eigen::Vector3d& x, Eigen::MatrixXd* jac) {
    return residuals(s, hb, p.length_scale, x(0), x.tail<2>(), jac);
  };
  Eigen::Vector3d xbest(0.5, 0.0, 0.0);
  double fbest = big;
  if (std::isfinite(guess_theta) && guess_v.allFinite())
    xbest = Eigen::Vector3d(std::clamp(guess_theta, 0.05, p.theta_max), guess_v.x(), guess_v.y());
  else
    xbest = nelder_mead(cost, xbest, Eigen::Vector3d(0.3, 0.3, 0.3), 40, fbest);
  Eigen::MatrixXd J;
  Eigen::VectorXd r = resid(xbest, &J);
  fbest = inside(xbest) ? r.squaredNorm() : big;
  levenberg_marquardt(resid, inside, big, xbest, fbest, r, J);
  judge(e, xbest, fbest, J, n - hb.size() - 3, sigma, p);
  return e;
}

}  // namespace adfield
