#pragma once
// The uncertainty of theta, v and its share of the map's (smoother.hpp): a Laplace covariance
// of a log likelihood in (theta, vx, vy), carried to the map by the delta method.
#include <cmath>
#include <functional>

#include <Eigen/Core>

#include "field/types.hpp"

namespace adfield {

/// A log likelihood's value, gradient (central differences) and Hessian (forward differences) in
/// (theta, vx, vy) at p, steps h = (max(2 % of theta, 1e-3), 0.01, 0.01): 10 evaluations.
struct LocalQuadratic {
  FieldParams at{NAN, Vec2::Zero()};  ///< the point p
  double f0 = 0;
  Eigen::Vector3d grad = Eigen::Vector3d::Zero();
  Eigen::Matrix3d hess = Eigen::Matrix3d::Zero();
};
LocalQuadratic local_quadratic(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p);
/// The same with the Hessian known (hess, returned as .hess): the gradient by forward differences
/// corrected by hess's diagonal, (f(p + h_i e_i) - f(p)) / h_i - hess_ii h_i / 2, local_quadratic's
/// steps: 4 evaluations. Exact on a quadratic whose Hessian is hess.
LocalQuadratic local_gradient(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p,
                              const Eigen::Matrix3d& hess);

/// The inverse of minus the Hessian of loglik at p, by finite differences (steps 2 % of theta,
/// 0.01 in v; 10 evaluations), its eigenvalues floored so that no direction's standard deviation
/// exceeds max(theta, 1).
Eigen::Matrix3d laplace_covariance(const std::function<double(const FieldParams&)>& loglik, const FieldParams& p);
/// The same from a Hessian already made at p (local_quadratic's): what the other overload returns
/// when hess is local_quadratic(loglik, p).hess.
Eigen::Matrix3d laplace_covariance(const Eigen::Matrix3d& hess, const FieldParams& p);

/// The map's variance from the parameters' (delta method along cov's principal axes):
/// sum_i ((mu(p + s_i) - mu(p - s_i)) / 2)^2, s_i = sqrt(lambda_i) q_i. mean(fp, &frame) writes the
/// mean at the step wanted and returns its log likelihood (a pair with a non-finite one is left
/// out). rows, cols: the frame's size.
Frame delta_method_variance(const std::function<double(const FieldParams&, Frame*)>& mean, const FieldParams& p,
                            const Eigen::Matrix3d& cov, int rows, int cols);

}  // namespace adfield
