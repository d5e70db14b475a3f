#pragma once
// The marginal likelihood as an estimator of theta and v (smoother.hpp): Nelder-Mead on
// (log theta, vx, vy), maximising a log likelihood such as the fit subset's (SubsetProblem).
#include <cmath>
#include <functional>

#include "field/types.hpp"
#include "recon/param_uncertainty.hpp"

namespace adfield {

struct ParamFit {
  FieldParams params;
  double lml_start = NAN, lml = NAN;  ///< per measurement of the subset, at start and at the optimum
  int evaluations = 0, measurements = 0;
  bool converged = false;  ///< the simplex shrank below the tolerance (not the evaluation cap)
  /// newton_polish: the last local quadratic it made (its .at the point; NaN theta: none). When
  /// .at is params (a converged search), its Hessian is the Laplace covariance's there.
  LocalQuadratic last;
};

using LogLikelihood = std::function<double(const FieldParams&)>;

/// Maximises loglik (of `measurements` measurements) from start within theta <= theta_max,
/// |v| <= v_max (points outside count -inf and are not evaluated). The first simplex spans 0.3 in
/// log theta and 0.15 in v, times simplex_scale; at most max_evaluations evaluations.
ParamFit fit_field_params(const LogLikelihood& loglik, int measurements, const FieldParams& start, double theta_max,
                          double v_max, int max_evaluations = 120, double simplex_scale = 1.0);

/// Newton steps in (theta, vx, vy) on loglik from start: the gradient and Hessian of
/// local_quadratic (param_uncertainty.hpp), a step taken only where minus the Hessian is positive
/// definite, at most 3 in its metric (3 standard deviations), within theta <= theta_max,
/// |v| <= v_max, and kept only if the likelihood rises (else halved once); at most max_steps steps,
/// fewer once a step's predicted gain is below 0.01. converged: it stopped for that reason.
/// lml_start and lml per measurement; evaluations counted (the point a step moved to is not
/// evaluated again as the next stencil's centre). last: the last stencil's quadratic.
/// saddle_free (the search's): where minus the Hessian is not positive definite, the step is
/// taken with its eigenvalues' magnitudes (uphill in every direction), and a step that would take
/// theta to or below 0 is shortened to end at a quarter of it, rather than stopping there.
ParamFit newton_polish(const LogLikelihood& loglik, int measurements, const FieldParams& start, double theta_max,
                       double v_max, int max_steps = 2, bool saddle_free = false);

/// One step of newton_polish's from start with the Hessian given (say another subset's, scaled to
/// this one's size) and the gradient of local_gradient (param_uncertainty.hpp), its length then
/// corrected by the likelihood's curvature along it (from the start's value and slope and the
/// point stepped to: exact on a quadratic whose Hessian is a multiple of hess): 5-6 evaluations
/// against newton_polish's 11. last: that gradient with hess.
ParamFit newton_step_with_hessian(const LogLikelihood& loglik, int measurements, const FieldParams& start,
                                  const Eigen::Matrix3d& hess, double theta_max, double v_max);

}  // namespace adfield
