#include <catch2/catch.hpp>

#include "common/errors.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"
#include "recon/reconstruction.hpp"

using namespace adfield;

TEST_CASE("with true parameters and the oracle view scope, a stationary formation reconstructs its view", "[recon]") {
  const Grid g{60, 60, 0.8};
  const FieldParams truth{1.0, Vec2(0.3, -0.2)};
  const FormationParams f{5};
  Frame z = gaussian_blobs(g, {{28, 32, 15.0, 6, 8}});
  Solver solver(g, truth, 0.1);
  Reconstruction rec(g, 0.1, f);
  const Cell c{30, 30};
  for (int k = 0; k <= 150; ++k) {
    if (k > 0) solver.step(z);
    rec.advance(k, truth.theta, truth.v, c, view_scope_oracle(z, f, c));
    const Frame& zh = rec.estimate();
    REQUIRE((zh.block(25, 25, 11, 11) - z.block(25, 25, 11, 11)).abs().maxCoeff() == 0.0);
    // Outside the view scope z_hat comes from propagating what was seen; it never does worse
    // than knowing nothing (z_hat = 0): the solver keeps a non-negative field non-negative up to
    // round-off and bounded by the truth, since both evolve by the same linear operator.
    REQUIRE(mapping_error(z, zh) <= mapping_error(z, Frame::Zero(g.rows, g.cols)));
  }
  CHECK(mapping_error(z, rec.estimate()) < 0.9 * z.abs().sum());
}

TEST_CASE("rerun replays the history with new parameters", "[recon]") {
  const Grid g{40, 40, 0.8};
  const FormationParams f{3};
  Reconstruction a(g, 0.1, f), b(g, 0.1, f);
  const Frame patch = Frame::Constant(7, 7, 2.0);
  for (int k = 0; k < 20; ++k) {
    const Cell c{10 + k, 15};
    a.advance(k, 0.2, Vec2::Zero(), c, patch);  // wrong parameters first
    b.advance(k, 1.0, Vec2(0.5, 0.1), c, patch);
  }
  a.rerun(1.0, Vec2(0.5, 0.1));
  CHECK((a.estimate() - b.estimate()).abs().maxCoeff() < 1e-12);
  CHECK_THROWS_AS(a.advance(5, 1.0, Vec2::Zero(), Cell{10, 10}, patch), ParameterError);
  CHECK_THROWS_AS(b.advance(20, 1.0, Vec2::Zero(), Cell{1, 10}, patch), ParameterError);
}

TEST_CASE("the view-scope estimate is the filter's second-order Taylor patch", "[recon]") {
  const FormationParams f{5};
  const double dx = 0.8;
  CooperativeKF kf(FilterParams{}, f, dx);
  // A quadratic with isotropic curvature and a twist, measured without noise at the corners.
  const auto q = [](double x, double y) { return 9.0 + 0.2 * x - 0.1 * y - 0.05 * (x * x + y * y) + 0.02 * x * y; };
  std::array<double, 4> p{};
  const auto d = robot_offsets(f, dx);
  for (int i = 0; i < 4; ++i)
    p[static_cast<size_t>(i)] = q(d[static_cast<size_t>(i)].x(), d[static_cast<size_t>(i)].y());
  kf.init(p);
  const Frame patch = view_scope_estimate(kf, f, dx);
  REQUIRE(patch.rows() == 11);
  // init() takes L = 0, so the corners and the gradient are exact and the centre is off by the
  // curvature term rho^2/2 * L = 8 * (-0.2) = -1.6; the corners carry the measured values.
  CHECK(patch(0, 0) == Approx(p[0]).margin(1e-9));
  CHECK(patch(10, 10) == Approx(p[3]).margin(1e-9));
  CHECK(patch(0, 10) == Approx(p[1]).margin(1e-9));
  CHECK(patch(5, 5) == Approx(q(0, 0) - 1.6).margin(1e-9));
}
