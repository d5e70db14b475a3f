#include "recon/param_uncertainty.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace adfield {

namespace {
Eigen::Vector3d stencil_steps(const FieldParams& p) {
  return Eigen::Vector3d(std::max(0.02 * p.theta, 1e-3), 0.01, 0.01);
}
}  // namespace

LocalQuadratic local_gradient(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p,
                              const Eigen::Matrix3d& hess) {
  const Eigen::Vector3d x0(p.theta, p.v.x(), p.v.y());
  const Eigen::Vector3d h = stencil_steps(p);
  LocalQuadratic q;
  q.at = p;
  q.f0 = loglik(p);
  q.hess = hess;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d x = x0;
    x(i) += h(i);
    const double fi = loglik(FieldParams{std::max(x(0), 1e-6), Vec2(x(1), x(2))});
    q.grad(i) = (fi - q.f0) / h(i) - 0.5 * hess(i, i) * h(i);
  }
  return q;
}

LocalQuadratic local_quadratic(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p) {
  const Eigen::Vector3d x0(p.theta, p.v.x(), p.v.y());
  const Eigen::Vector3d h = stencil_steps(p);
  auto f = [&](const Eigen::Vector3d& x) { return loglik(FieldParams{std::max(x(0), 1e-6), Vec2(x(1), x(2))}); };
  // Forward differences: f(x0), f(x0 + h_i e_i), f(x0 - h_i e_i), f(x0 + h_i e_i + h_j e_j): 10 evaluations.
  LocalQuadratic q;
  q.at = p;
  const double f0 = f(x0);
  q.f0 = f0;
  Eigen::Vector3d fp, fm;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e(i) = h(i);
    fp(i) = f(x0 + e);
    fm(i) = f(x0 - e);
    q.grad(i) = (fp(i) - fm(i)) / (2.0 * h(i));
  }
  Eigen::Matrix3d& H = q.hess;
  for (int i = 0; i < 3; ++i) {
    H(i, i) = (fp(i) - 2.0 * f0 + fm(i)) / (h(i) * h(i));
    for (int j = 0; j < i; ++j) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d(i) = h(i);
      d(j) = h(j);
      H(i, j) = H(j, i) = (f(x0 + d) - fp(i) - fp(j) + f0) / (h(i) * h(j));
    }
  }
  return q;
}

Eigen::Matrix3d laplace_covariance(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p) {
  return laplace_covariance(local_quadratic(loglik, p).hess, p);
}

Eigen::Matrix3d laplace_covariance(const Eigen::Matrix3d& H, const FieldParams& p) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(-H);
  Eigen::Vector3d lam = es.eigenvalues();
  // Information floor: at most a standard deviation of theta (or 1 in v) along any direction.
  const double floor = 1.0 / std::max({p.theta * p.theta, 1.0});
  for (int i = 0; i < 3; ++i) lam(i) = std::max(lam(i), floor);
  return es.eigenvectors() * lam.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

Frame delta_method_variance(const std::function<double(const FieldParams&, Frame*)>& mean, const FieldParams& p,
                            const Eigen::Matrix3d& cov, int rows, int cols) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Frame var = Frame::Zero(rows, cols);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d step = std::sqrt(std::max(es.eigenvalues()(i), 0.0)) * es.eigenvectors().col(i);
    Frame up, down;
    const double lu = mean(FieldParams{std::max(p.theta + step(0), 1e-6), p.v + step.tail<2>()}, &up);
    const double ld = mean(FieldParams{std::max(p.theta - step(0), 1e-6), p.v - step.tail<2>()}, &down);
    if (!std::isfinite(lu) || !std::isfinite(ld)) continue;
    var += (0.5 * (up - down)).square();
  }
  return var;
}

}  // namespace adfield
