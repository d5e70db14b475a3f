#include "recon/marginal.hpp"

#include <algorithm>
#include <array>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>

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
      if (fe > fr) x[worst] = xe, f[worst] = fe;
      else x[worst] = xr, f[worst] = fr;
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

ParamFit refine_field_params(const LogLikelihood& loglik, int measurements, const FieldParams& start,
                             double theta_max, double v_max, int iterations, int max_evaluations) {
  ParamFit out;
  out.params = start;
  out.measurements = measurements;
  const double minus_inf = -std::numeric_limits<double>::infinity();
  auto eval = [&](const Eigen::Vector3d& x) {
    const FieldParams fp{std::exp(x(0)), Vec2(x(1), x(2))};
    if (!(fp.theta <= theta_max) || fp.v.norm() > v_max) return minus_inf;
    ++out.evaluations;
    return loglik(fp);
  };
  Eigen::Vector3d x(std::log(std::max(start.theta, 1e-3)), start.v.x(), start.v.y());
  double fx = eval(x);
  out.lml_start = out.lml = fx / measurements;
  const Eigen::Vector3d h(0.02, 0.01, 0.01), radius(0.3, 0.1, 0.1);
  for (int it = 0; it < iterations && std::isfinite(fx) && out.evaluations + 10 <= max_evaluations; ++it) {
    // Central differences: f(x +- h_i e_i) for the gradient and the diagonal, f(x + h_i e_i + h_j e_j)
    // for the off-diagonal (9 evaluations beside f(x)).
    Eigen::Vector3d fp, fm, g;
    Eigen::Matrix3d H;
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e(i) = h(i);
      fp(i) = eval(x + e);
      fm(i) = eval(x - e);
      g(i) = (fp(i) - fm(i)) / (2.0 * h(i));
      H(i, i) = (fp(i) - 2.0 * fx + fm(i)) / (h(i) * h(i));
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < i; ++j) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d(i) = h(i);
        d(j) = h(j);
        H(i, j) = H(j, i) = (eval(x + d) - fp(i) - fp(j) + fx) / (h(i) * h(j));
      }
    if (!g.allFinite() || !H.allFinite()) break;
    const Eigen::LLT<Eigen::Matrix3d> llt(-H);
    if (llt.info() != Eigen::Success) break;  // not concave here: Nelder-Mead instead
    Eigen::Vector3d step = llt.solve(g);
    const double cut = (step.cwiseAbs().array() / radius.array()).maxCoeff();
    if (cut > 1.0) step /= cut;
    bool improved = false;
    for (int half = 0; half < 4 && !improved && out.evaluations < max_evaluations; ++half, step *= 0.5) {
      const double fn = eval(x + step);
      if (fn > fx) {
        const double gain = fn - fx;
        x += step;
        fx = fn;
        improved = true;
        if (step.cwiseAbs().maxCoeff() < 3e-3 && gain < 1e-2) out.converged = true;
      }
    }
    if (!improved) {
      // No step gains: x is the optimum to the differences' resolution when the Newton step is
      // already below the tolerance, else the model is poor here.
      out.converged = llt.solve(g).cwiseAbs().maxCoeff() < 3e-3;
      break;
    }
    if (out.converged) break;
  }
  out.params = FieldParams{std::exp(x(0)), Vec2(x(1), x(2))};
  out.lml = fx / measurements;
  return out;
}

}  // namespace adfield
