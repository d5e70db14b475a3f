// The exponential propagator (lib/recon/propagator.*): against the solver's SSP-RK3 frames,
// Eigen's matrix exponential (the dense Pade and the tridiagonal Taylor series), and its adjoint
// by the dot-product test.
#include <catch2/catch.hpp>

#include <random>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "field/initial.hpp"
#include "field/solver.hpp"
#include "recon/propagator.hpp"

using namespace adfield;
using Mat = Eigen::MatrixXd;

TEST_CASE("the exponential propagator matches the solver's SSP-RK3 frames", "[recon][smoother]") {
  const Grid g{40, 50, 0.8};
  const FieldParams p{1.0, Vec2(0.6, -0.8)};
  const double ts = 0.1;
  Frame z = gaussian_blobs(g, {{17, 21, 20.0, 5, 7}});
  apply_dirichlet(z);
  const Frame z0 = z;
  Solver solver(g, p, ts);
  for (int k = 0; k < 100; ++k) solver.step(z);
  const Propagator prop(g, p, ts);
  const Frame ze = prop.forward(z0, 100);
  // Time discretisation only: RK3's error, a small fraction of the peak.
  CHECK((ze - z).abs().maxCoeff() < 1e-3 * z0.abs().maxCoeff());
  CHECK((ze - z).abs().maxCoeff() > 0.0);
  // The semigroup property and the boundary ring.
  CHECK((prop.forward(prop.forward(z0, 40), 60) - ze).abs().maxCoeff() < 1e-12 * z0.abs().maxCoeff());
  CHECK(ze.row(0).abs().maxCoeff() == 0.0);
  CHECK(ze.col(g.cols - 1).abs().maxCoeff() == 0.0);
}

TEST_CASE("expm agrees with Eigen's matrix exponential, including with scaling", "[recon][smoother]") {
  const Grid g{40, 50, 0.8};
  for (double ts : {0.1, 5.0}) {  // one-step norm below and above the Pade degree-13 bound
    const Mat L = ts * Propagator::row_operator(g, FieldParams{1.0, Vec2(0.6, -0.8)});
    const Mat want = L.exp();
    INFO("ts " << ts);
    CHECK((expm(L) - want).cwiseAbs().maxCoeff() < 1e-12 * want.cwiseAbs().maxCoeff());
  }
}

TEST_CASE("the tridiagonal expm agrees with Eigen's and the Pade one, at any norm", "[recon][smoother]") {
  const Grid g{40, 50, 0.8};
  for (const FieldParams& p :
       {FieldParams{1.0, Vec2(0.6, -0.8)}, FieldParams{0.05, Vec2(2.5, 0.0)}, FieldParams{3.0, Vec2(-1.0, 0.3)}})
    for (double ts : {0.01, 0.1, 0.9, 5.0}) {  // norms from below 1 (no squaring) to 2^8 or so
      const Mat L = ts * Propagator::row_operator(g, p);
      const Mat want = L.exp();
      const Mat got = expm_tridiagonal(g.rows - 2, L(1, 0), L(0, 0), L(0, 1));
      INFO("theta " << p.theta << " vx " << p.v.x() << " ts " << ts);
      CHECK((got - want).cwiseAbs().maxCoeff() < 1e-12 * want.cwiseAbs().maxCoeff());
      CHECK((got - expm(L)).cwiseAbs().maxCoeff() < 1e-12 * want.cwiseAbs().maxCoeff());
    }
  // n = 1: the scalar exponential.
  CHECK(expm_tridiagonal(1, 7.0, -0.3, 9.0)(0, 0) == Approx(std::exp(-0.3)).epsilon(1e-15));
}

TEST_CASE("the propagator's adjoint passes the dot-product test to round-off", "[recon][smoother]") {
  const Grid g{23, 31, 0.8};
  const FieldParams p{0.7, Vec2(0.9, 0.4)};
  const Propagator prop(g, p, 0.1);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  Frame x(g.rows, g.cols), y(g.rows, g.cols);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = n01(rng), y.data()[i] = n01(rng);
  apply_dirichlet(x);
  apply_dirichlet(y);
  for (int steps : {1, 17, 250}) {
    const double lhs = (prop.forward(x, steps) * y).sum();
    const double rhs = (x * prop.adjoint(y, steps)).sum();
    INFO("steps " << steps << ": <Fx, y> = " << lhs << ", <x, F*y> = " << rhs);
    CHECK(std::abs(lhs - rhs) <= 1e-13 * (std::abs(lhs) + x.matrix().norm() * y.matrix().norm()));
  }
}
