// The marginal estimator's searches and the parameter uncertainty (lib/recon: marginal,
// param_uncertainty) on log likelihoods whose optimum, Hessian or covariance is known in closed
// form.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>

#include <Eigen/Dense>

#include "recon/marginal.hpp"
#include "recon/param_uncertainty.hpp"

using namespace adfield;
using Mat = Eigen::MatrixXd;

namespace {
// A Gaussian log likelihood in (theta, vx, vy): covariance C (sd 0.2 / 0.3 / 0.22), maximum at mu.
struct GaussianLoglik {
  Eigen::Matrix3d C, P;
  Eigen::Vector3d mu{1.3, 0.5, -0.4};
  GaussianLoglik() {
    C << 0.04, 0.01, 0.0, 0.01, 0.09, -0.02, 0.0, -0.02, 0.05;
    P = C.inverse();
  }
  double operator()(const FieldParams& p) const {
    const Eigen::Vector3d d = Eigen::Vector3d(p.theta, p.v.x(), p.v.y()) - mu;
    return -0.5 * d.dot(P * d);
  }
};
}  // namespace

TEST_CASE("Nelder-Mead finds a known optimum, respects the bounds and reports the cap", "[recon][smoother]") {
  // A concave quadratic in (log theta, vx, vy) with its maximum at theta = 0.7, v = (0.4, -0.2).
  const Eigen::Vector3d opt(std::log(0.7), 0.4, -0.2);
  auto f = [&](const FieldParams& p) {
    const Eigen::Vector3d d = Eigen::Vector3d(std::log(p.theta), p.v.x(), p.v.y()) - opt;
    return -100.0 * (d(0) * d(0) + 2 * d(1) * d(1) + 3 * d(2) * d(2) + d(0) * d(1));
  };
  const ParamFit fit = fit_field_params(f, 100, FieldParams{1.2, Vec2(0, 0)}, 5.0, 2.0);
  CHECK(fit.converged);
  CHECK(fit.params.theta == Approx(0.7).epsilon(0.01));
  CHECK(fit.params.v.x() == Approx(0.4).margin(0.01));
  CHECK(fit.params.v.y() == Approx(-0.2).margin(0.01));
  CHECK(fit.lml > fit.lml_start);
  CHECK(fit.evaluations <= 120);
  // The optimum outside |v| <= 0.3: the answer stays inside.
  const ParamFit bounded = fit_field_params(f, 100, FieldParams{1.2, Vec2(0, 0)}, 5.0, 0.3);
  CHECK(bounded.params.v.norm() <= 0.3 + 1e-12);
  // A cap of 8 evaluations: not converged, and no more evaluations than allowed (+ a shrink).
  const ParamFit capped = fit_field_params(f, 100, FieldParams{1.2, Vec2(0, 0)}, 5.0, 2.0, 8);
  CHECK_FALSE(capped.converged);
  CHECK(capped.evaluations <= 8 + 3);
}

TEST_CASE("Newton polishing reaches a quadratic's optimum, keeps to the bounds and refuses a saddle",
          "[recon][smoother]") {
  // A Gaussian log likelihood in (theta, vx, vy), sd 0.2 / 0.3 / 0.22, maximum at (1.3, 0.5, -0.4):
  // finite differences are exact on a quadratic, so one step lands on the optimum.
  const GaussianLoglik g;
  const Eigen::Matrix3d& P = g.P;
  const Eigen::Vector3d& mu = g.mu;
  auto f = [&](const FieldParams& p) { return g(p); };
  const LocalQuadratic q = local_quadratic(f, FieldParams{1.1, Vec2(0.6, -0.3)});
  CHECK((q.grad - P * (mu - Eigen::Vector3d(1.1, 0.6, -0.3))).norm() < 1e-6);
  CHECK((q.hess + P).norm() < 1e-4 * P.norm());
  // From about 1.2 sd away: one step, then a converged second stencil around the point stepped to,
  // whose value is kept (20 evaluations, not 21).
  const ParamFit near = newton_polish(f, 100, FieldParams{1.1, Vec2(0.6, -0.3)}, 5.0, 2.0);
  CHECK(near.converged);
  CHECK(near.params.theta == Approx(1.3).margin(1e-6));
  CHECK(near.params.v.x() == Approx(0.5).margin(1e-6));
  CHECK(near.params.v.y() == Approx(-0.4).margin(1e-6));
  CHECK(near.lml > near.lml_start);
  CHECK(near.evaluations == 20);
  // From 8 sd away the step is cut to 3 sd in the Hessian's metric: closer, not there.
  const FieldParams far{1.3 + 8 * 0.2, Vec2(0.5, -0.4)};
  const ParamFit cut = newton_polish(f, 100, far, 5.0, 2.0, 1);
  CHECK_FALSE(cut.converged);
  const Eigen::Vector3d moved = Eigen::Vector3d(cut.params.theta, cut.params.v.x(), cut.params.v.y()) -
                                Eigen::Vector3d(far.theta, far.v.x(), far.v.y());
  CHECK(std::sqrt(moved.dot(P * moved)) == Approx(3.0).epsilon(1e-4));
  CHECK(cut.lml > cut.lml_start);
  // The optimum beyond |v| <= 0.5: no step leaves the bounds (the start is kept).
  const ParamFit bounded = newton_polish(f, 100, FieldParams{1.1, Vec2(0.3, -0.3)}, 5.0, 0.45);
  CHECK(bounded.params.v.norm() <= 0.45);
  // A saddle (minus the Hessian not positive definite): no step, the start returned.
  auto saddle = [](const FieldParams& p) { return -p.theta * p.theta + p.v.x() * p.v.x() - p.v.y() * p.v.y(); };
  const ParamFit none = newton_polish(saddle, 100, FieldParams{1.0, Vec2(0.2, 0.1)}, 5.0, 2.0);
  CHECK(none.params.theta == 1.0);
  CHECK(none.params.v == Vec2(0.2, 0.1));
  CHECK(none.evaluations == 10);
}

TEST_CASE("the search's saddle-free Newton steps climb out of a convex region and stay at theta > 0",
          "[recon][smoother]") {
  // -(vx^2 - 1)^2 - (theta - 1)^2 - vy^2: maxima at vx = +-1; at vx = 0.3 the curvature in vx is
  // positive (12 vx^2 - 4 < 0 for minus it), so minus the Hessian is not positive definite.
  auto f = [](const FieldParams& p) {
    const double a = p.v.x() * p.v.x() - 1.0;
    return -a * a - (p.theta - 1.0) * (p.theta - 1.0) - p.v.y() * p.v.y();
  };
  const FieldParams start{1.0, Vec2(0.3, 0.0)};
  const ParamFit stops = newton_polish(f, 100, start, 5.0, 2.0, 12);
  CHECK(stops.params.v == start.v);
  CHECK_FALSE(stops.converged);
  const ParamFit climbs = newton_polish(f, 100, start, 5.0, 2.0, 12, true);
  CHECK(climbs.converged);
  CHECK(climbs.params.v.x() == Approx(1.0).margin(0.05));  // converged: a predicted gain under 0.01
  CHECK(climbs.lml > climbs.lml_start);
  // A Gaussian whose optimum is at theta = -0.5: from theta = 0.1 the step (and its half) would
  // cross 0, so the plain step stops; the search's goes to a quarter of theta and climbs.
  const GaussianLoglik g;
  auto h = [&](const FieldParams& p) { return g(FieldParams{p.theta + 1.8, p.v}); };
  const FieldParams low{0.1, Vec2(0.5, -0.4)};
  const ParamFit plain = newton_polish(h, 100, low, 5.0, 2.0, 1);
  CHECK(plain.params.theta == low.theta);
  const ParamFit kept = newton_polish(h, 100, low, 5.0, 2.0, 1, true);
  CHECK(kept.params.theta == Approx(0.025).margin(0.01));
  CHECK(kept.params.theta > 0.0);
  CHECK(kept.lml > kept.lml_start);
}

TEST_CASE("a Newton step with a given Hessian: exact with the true one, closer with a wrong one", "[recon][smoother]") {
  const GaussianLoglik g;
  const Eigen::Matrix3d& P = g.P;
  const Eigen::Vector3d& mu = g.mu;
  auto f = [&](const FieldParams& p) { return g(p); };
  // The corrected forward differences are exact on a quadratic whose Hessian is the one given.
  const FieldParams at{1.1, Vec2(0.6, -0.3)};
  const LocalQuadratic q = local_gradient(f, at, -P);
  CHECK((q.grad - P * (mu - Eigen::Vector3d(1.1, 0.6, -0.3))).norm() < 1e-6);
  CHECK(q.f0 == g(at));
  // Uncorrected they would be off by P_ii h_i / 2: the correction is what makes the test pass.
  const LocalQuadratic zero = local_gradient(f, at, Eigen::Matrix3d::Zero());
  CHECK((zero.grad - q.grad).norm() > 0.1);
  // One step lands on the optimum in 5 evaluations (newton_polish: 11 for the same step).
  const ParamFit exact = newton_step_with_hessian(f, 100, at, -P, 5.0, 2.0);
  CHECK(exact.evaluations == 5);
  CHECK(exact.params.theta == Approx(1.3).margin(1e-6));
  CHECK(exact.params.v.x() == Approx(0.5).margin(1e-6));
  CHECK(exact.params.v.y() == Approx(-0.4).margin(1e-6));
  CHECK(exact.lml > exact.lml_start);
  // A Hessian 40 % too large (a subset's scaled by size was up to 1 / 0.7 of the subset's own): the
  // step falls short, and the curvature along it stretches it to the optimum, up to the gradient's
  // error from the wrong diagonal (one more evaluation).
  auto dist = [&](const FieldParams& p) {
    const Eigen::Vector3d d = Eigen::Vector3d(p.theta, p.v.x(), p.v.y()) - mu;
    return std::sqrt(d.dot(P * d));
  };
  const ParamFit off = newton_step_with_hessian(f, 100, at, -1.4 * P, 5.0, 2.0);
  CHECK(off.evaluations == 6);
  CHECK(dist(off.params) < 0.05 * dist(at));
  // Exact with an exact gradient: the same Hessian, the gradient's correction with the true one.
  CHECK(dist(newton_step_with_hessian(f, 100, at, -P, 5.0, 2.0).params) < 1e-6);
  // A Hessian that is not negative definite: no step.
  const ParamFit none = newton_step_with_hessian(f, 100, at, P, 5.0, 2.0);
  CHECK(none.params.v == at.v);
  CHECK(none.evaluations == 4);
}

TEST_CASE("the Laplace covariance of a Gaussian log likelihood is its covariance", "[recon][smoother]") {
  const GaussianLoglik g;
  auto f = [&](const FieldParams& p) { return g(p); };
  const Eigen::Matrix3d cov = laplace_covariance(f, FieldParams{1.3, Vec2(0.5, -0.4)});
  CHECK((cov - g.C).norm() < 1e-6);
  // A flat likelihood: the floor, sd = max(theta, 1) along every direction.
  const Eigen::Matrix3d flat = laplace_covariance([](const FieldParams&) { return 0.0; }, FieldParams{2.0, Vec2(0, 0)});
  CHECK((flat - 4.0 * Eigen::Matrix3d::Identity()).norm() < 1e-12);
}

TEST_CASE("the delta method carries a parameter covariance through a linear map exactly", "[recon][smoother]") {
  // mu(p) = F0 + theta F1 + vx F2 + vy F3: the variance is sum_ij J_i C_ij J_j per cell.
  const int R = 4, Cc = 5;
  const Frame F1 = Frame::Random(R, Cc), F2 = Frame::Random(R, Cc), F3 = Frame::Random(R, Cc);
  Eigen::Matrix3d C;
  C << 0.02, 0.005, 0.0, 0.005, 0.03, 0.01, 0.0, 0.01, 0.04;
  auto mean = [&](const FieldParams& p, Frame* out) {
    *out = 1.0 + p.theta * F1 + p.v.x() * F2 + p.v.y() * F3;
    return -1.0;
  };
  const Frame var = delta_method_variance(mean, FieldParams{1.0, Vec2(0.2, 0.1)}, C, R, Cc);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < Cc; ++c) {
      const Eigen::Vector3d J(F1(r, c), F2(r, c), F3(r, c));
      CHECK(var(r, c) == Approx(J.dot(C * J)).epsilon(1e-10));
    }
}
