#include "recon/marginal.hpp"

#include <algorithm>
#include <array>
#include <functional>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "recon/param_uncertainty.hpp"

namespace adfield {

ParamFit fit_field_params(const LogLikelihood& loglik, int measurements, const FieldParams& start, double theta_max,
                          double v_max, int max_evaluations, double simplex_scale) {
  ParamFit out;
  out.params = start;
  out.measurements = measurements;
  auto eval = [&](const Eigen::Vector3d& x) {
    const FieldParams fp{std::exp(x(0)), Vec2(x(1), x(2))};
    if (!(fp.theta <= theta_max) || fp.v.norm() > v_max) return -std::numeric_limits<double>::infinity();
    ++out.evaluations;
    return loglik(fp);
  };
  const double th0 = std::max(start.theta, 1e-3);
  std::array<Eigen::Vector3d, 4> x;
  x[0] = Eigen::Vector3d(std::log(th0), start.v.x(), start.v.y());
  for (int i = 1; i < 4; ++i) {
    x[static_cast<size_t>(i)] = x[0];
    x[static_cast<size_t>(i)](i - 1) += simplex_scale * (i == 1 ? 0.3 : 0.15);
  }
  std::array<double, 4> f;
  for (size_t i = 0; i < 4; ++i) f[i] = eval(x[i]);
  out.lml_start = f[0] / out.measurements;
  while (out.evaluations < max_evaluations) {
    std::array<size_t, 4> o{0, 1, 2, 3};
    std::sort(o.begin(), o.end(), [&](size_t a, size_t b) { return f[a] > f[b]; });
    const size_t best = o[0], worst = o[3], second = o[2];
    double size = 0;
    for (size_t i = 1; i < 4; ++i) size = std::max(size, (x[o[i]] - x[best]).cwiseAbs().maxCoeff());
    if (size < 3e-3 && std::abs(f[best] - f[worst]) < 1e-2) {
      out.converged = true;
      break;
    }
    const Eigen::Vector3d c = (x[o[0]] + x[o[1]] + x[o[2]]) / 3.0;
    const Eigen::Vector3d xr = c + (c - x[worst]);
    const double fr = eval(xr);
    if (fr > f[best]) {
      const Eigen::Vector3d xe = c + 2.0 * (c - x[worst]);
      const double fe = eval(xe);
      if (fe > fr)
        x[worst] = xe, f[worst] = fe;
      else
        x[worst] = xr, f[worst] = fr;
    } else if (fr > f[second]) {
      x[worst] = xr, f[worst] = fr;
    } else {
      const Eigen::Vector3d xc = c + 0.5 * (x[worst] - c);
      const double fc = eval(xc);
      if (fc > f[worst]) {
        x[worst] = xc, f[worst] = fc;
      } else {
        for (size_t i = 1; i < 4; ++i) {
          x[o[i]] = x[best] + 0.5 * (x[o[i]] - x[best]);
          f[o[i]] = eval(x[o[i]]);
        }
      }
    }
  }
  size_t best = 0;
  for (size_t i = 1; i < 4; ++i)
    if (f[i] > f[best]) best = i;
  out.params = FieldParams{std::exp(x[best](0)), Vec2(x[best](1), x[best](2))};
  out.lml = f[best] / out.measurements;
  return out;
}

namespace {
// Evaluations of loglik, counted; the point a step moved to is the next stencil's centre: its value
// is kept, not evaluated again.
struct Counted {
  const LogLikelihood& loglik;
  ParamFit& out;
  FieldParams last{NAN, Vec2::Zero()};
  double last_value = NAN;
  double operator()(const FieldParams& fp) {
    if (fp.theta == last.theta && fp.v == last.v) return last_value;
    ++out.evaluations;
    last = fp;
    last_value = loglik(fp);
    return last_value;
  }
};

// One step from out.params by the quadratic q made there (f: its value): taken only where minus
// the Hessian is positive definite, at most 3 in its metric, inside the bounds, kept only if the
// likelihood rises (else halved once). rescale (a Hessian not made here): the step's length is
// corrected once by the likelihood's curvature along it, from f, the slope and the point stepped
// to (one more evaluation; exact when the Hessian is a multiple of the true one). False: no step
// (out.converged when the predicted gain was below 0.01 nats).
bool newton_step(const LocalQuadratic& q, Counted& counted, double theta_max, double v_max, ParamFit& out, double& f,
                 bool rescale = false, bool saddle_free = false) {
  if (!std::isfinite(q.f0) || !q.grad.allFinite() || !q.hess.allFinite()) return false;
  const Eigen::LLT<Eigen::Matrix3d> llt(-q.hess);
  Eigen::Vector3d d;
  const bool definite = llt.info() == Eigen::Success;
  if (definite) {
    d = llt.solve(q.grad);
  } else if (saddle_free) {
    // Minus the Hessian with its eigenvalues' magnitudes: uphill along every direction, the
    // step's length set by the curvature's size (a saddle-free Newton step).
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(-q.hess);
    const Eigen::Vector3d lam = es.eigenvalues().cwiseAbs();
    if (!(lam.minCoeff() > 1e-9 * lam.maxCoeff())) return false;
    d = es.eigenvectors() * (es.eigenvectors().transpose() * q.grad).cwiseQuotient(lam);
  } else {
    return false;
  }
  const double gain = 0.5 * q.grad.dot(d);  // the quadratic model's rise; d^T (-H) d = 2 gain
  if (!(gain >= 0) || !std::isfinite(gain)) return false;
  if (gain < 0.01 && definite) {
    out.converged = true;
    return false;
  }
  const double metric = std::sqrt(2.0 * gain);
  const bool capped = metric > 3.0;
  if (capped) d *= 3.0 / metric;
  auto inside = [&](const Eigen::Vector3d& x) { return x(0) > 0 && x(0) <= theta_max && x.tail<2>().norm() <= v_max; };
  const Eigen::Vector3d x0(out.params.theta, out.params.v.x(), out.params.v.y());
  const double f_start = f;
  // The likelihood at x (-inf outside the bounds, not evaluated); x becomes the point where it rises.
  auto take = [&](const Eigen::Vector3d& x) {
    if (!inside(x)) return -std::numeric_limits<double>::infinity();
    const FieldParams p1{x(0), Vec2(x(1), x(2))};
    const double f1 = counted(p1);
    if (f1 > f) out.params = p1, f = f1;
    return f1;
  };
  if (rescale && inside(x0 + d)) {
    const double f1 = take(x0 + d);
    const double slope = q.grad.dot(d), curv = 2.0 * (f1 - f_start - slope);
    if (curv < 0 && std::isfinite(curv)) {
      const double t = std::clamp(-slope / curv, 0.25, capped ? 1.0 : 2.0);
      if (std::abs(t - 1.0) > 0.05) take(x0 + t * d);
    }
    return f > f_start;
  }
  // saddle_free: a step that would take theta to or below 0 (where the halving alone stopped near
  // theta = 0) is shortened to end at a quarter of it.
  if (saddle_free && x0(0) + d(0) <= 0) d *= 0.75 * x0(0) / -d(0);
  for (int half = 0; half < 2 && !(f > f_start); ++half, d *= 0.5) take(x0 + d);
  return f > f_start;
}
}  // namespace

ParamFit newton_polish(const LogLikelihood& loglik, int measurements, const FieldParams& start, double theta_max,
                       double v_max, int max_steps, bool saddle_free) {
  ParamFit out;
  out.params = start;
  out.measurements = measurements;
  Counted counted{loglik, out};
  double f = NAN;
  for (int step = 0; step < max_steps; ++step) {
    const LocalQuadratic& q = out.last = local_quadratic(std::ref(counted), out.params);
    if (step == 0) out.lml_start = q.f0 / measurements;
    f = q.f0;
    if (!newton_step(q, counted, theta_max, v_max, out, f, false, saddle_free)) break;
  }
  out.lml = f / measurements;
  return out;
}

ParamFit newton_step_with_hessian(const LogLikelihood& loglik, int measurements, const FieldParams& start,
                                  const Eigen::Matrix3d& hess, double theta_max, double v_max) {
  ParamFit out;
  out.params = start;
  out.measurements = measurements;
  Counted counted{loglik, out};
  const LocalQuadratic& q = out.last = local_gradient(std::ref(counted), start, hess);
  out.lml_start = q.f0 / measurements;
  double f = q.f0;
  newton_step(q, counted, theta_max, v_max, out, f, true);
  out.lml = f / measurements;
  return out;
}

}  // namespace adfield
