#include <catch2/catch.hpp>
#include <cmath>

#include "common/errors.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"

using namespace adfield;

namespace {

// Closed-form free-space solution of dz/dt = theta lap z - v.grad z for an isotropic Gaussian of
// amplitude A and variance s0^2 per axis centred at c0 (length units): the variance grows to
// s^2 = s0^2 + 2 theta t on each axis, the centre moves to c0 + v t, and the amplitude falls by
// s0^2 / s^2 in 2-D (sqrt(s0^2/s^2) per axis).
Frame exact_gaussian(const Grid& g, double A, double s0, Vec2 c0, const FieldParams& p, double t) {
  const double s2 = s0 * s0 + 2.0 * p.theta * t;
  const Vec2 c = c0 + p.v * t;
  Frame z(g.rows, g.cols);
  for (int r = 0; r < g.rows; ++r)
    for (int col = 0; col < g.cols; ++col) {
      const double x = r * g.dx - c.x(), y = col * g.dx - c.y();
      z(r, col) = A * (s0 * s0 / s2) * std::exp(-(x * x + y * y) / (2.0 * s2));
    }
  return z;
}

Frame run(Solver& s, Frame z, int steps) {
  for (int k = 0; k < steps; ++k) s.step(z);
  return z;
}

double centroid(const Frame& z, int axis, double dx) {
  double m = 0, w = 0;
  for (int r = 0; r < z.rows(); ++r)
    for (int c = 0; c < z.cols(); ++c) {
      m += z(r, c);
      w += z(r, c) * (axis == 0 ? r : c) * dx;
    }
  return w / m;
}

}  // namespace

TEST_CASE("Gaussian blob matches the closed-form solution away from the boundary", "[field]") {
  struct Case {
    double theta, vx, vy, dx, ts;
    int steps;
  };
  // Two parameter sets: the default grid/time step with field-1's drift, and a coarser grid
  // with strong diffusion, a different drift and a long time step that needs sub-steps.
  const Case cases[] = {{1.0, 0.6, -0.8, 0.8, 0.1, 300}, {2.5, -0.5, 0.9, 1.0, 0.5, 40}};
  for (const Case& k : cases) {
    const Grid g{160, 160, k.dx};
    const FieldParams p{k.theta, Vec2(k.vx, k.vy)};
    const double A = 20.0, s0 = 6.0;
    const Vec2 c0(80 * k.dx - k.vx * 15, 80 * k.dx - k.vy * 15);  // ends near the middle
    Solver solver(g, p, k.ts);
    Frame z = run(solver, exact_gaussian(g, A, s0, c0, p, 0.0), k.steps);
    const double t = k.ts * k.steps;
    const Frame ref = exact_gaussian(g, A, s0, c0, p, t);
    // Compare on the central 80x80 cells, where the boundary's influence is below 1e-9 of A.
    const double err = (z - ref).block(40, 40, 80, 80).abs().maxCoeff();
    const double peak = ref.maxCoeff();
    INFO("theta=" << k.theta << " substeps=" << solver.substeps() << " max error=" << err << " peak=" << peak);
    // Tolerance: second-order central differences at dx/s0 = 0.13-0.17 leave 0.56 % (case 1) and
    // 0.4 % (case 2) of the peak after the whole run; 1 % holds that without hiding a wrong sign,
    // drift speed or diffusivity (each of which is > 5 %). Convergence order is checked below.
    CHECK(err < 1e-2 * peak);
    // The amplitude falls as s0^2/(s0^2 + 2 theta t) and the centre moves by v t.
    CHECK(z.maxCoeff() == Approx(A * s0 * s0 / (s0 * s0 + 2 * k.theta * t)).epsilon(5e-3));
    CHECK(centroid(z, 0, g.dx) == Approx(c0.x() + k.vx * t).margin(0.01 * g.dx));
    CHECK(centroid(z, 1, g.dx) == Approx(c0.y() + k.vy * t).margin(0.01 * g.dx));
  }
}

TEST_CASE("the error against the closed form falls as dx^2", "[field]") {
  // Same physical problem on a grid of cell size dx and dx/2: a second-order scheme shrinks the
  // error about four times. Order between 1.8 and 2.2 is what a correct central scheme gives.
  const FieldParams p{1.0, Vec2(0.6, -0.8)};
  const double A = 20.0, s0 = 4.0, L = 64.0, t = 10.0;
  double errs[2];
  for (int i = 0; i < 2; ++i) {
    const double dx = i == 0 ? 0.8 : 0.4;
    const int n = static_cast<int>(L / dx);
    const Grid g{n, n, dx};
    const Vec2 c0(L / 2 - 3, L / 2 + 4);
    Solver solver(g, p, 0.05);
    Frame z = run(solver, exact_gaussian(g, A, s0, c0, p, 0.0), 200);
    errs[i] = (z - exact_gaussian(g, A, s0, c0, p, t)).abs().maxCoeff();
  }
  const double order = std::log2(errs[0] / errs[1]);
  INFO("errors " << errs[0] << " " << errs[1]);
  CHECK(order > 1.8);
  CHECK(order < 2.2);
}

TEST_CASE("mass is conserved while nothing reaches the boundary", "[field]") {
  const Grid g{140, 140, 0.8};
  const FieldParams p{1.0, Vec2(0.6, -0.8)};
  Solver solver(g, p, 0.1);
  Frame z = gaussian_blobs(g, {{70, 70, 20.0, 6, 6}});
  const double m0 = z.sum();
  z = run(solver, z, 100);
  // The central scheme is conservative: the interior sum changes only through boundary fluxes.
  // After 10 time units the blob (sigma 8.2 cells) is >= 57 cells = 7 sigma from every edge, so
  // those fluxes are ~1e-11 of the mass; 1e-10 relative is round-off plus that.
  CHECK(z.sum() == Approx(m0).epsilon(1e-10));
  // And the same run near an edge loses mass: the check above can fail.
  Frame near = gaussian_blobs(g, {{12, 70, 20.0, 6, 6}});
  const double n0 = near.sum();
  near = run(solver, near, 100);
  CHECK(near.sum() < n0 * (1 - 1e-4));
}

TEST_CASE("pure advection moves the centroid by v t", "[field]") {
  const Grid g{120, 120, 0.8};
  const FieldParams p{0.0, Vec2(0.7, -0.5)};
  Solver solver(g, p, 0.1);
  Frame z = gaussian_blobs(g, {{45, 75, 15.0, 8, 8}});
  const double x0 = centroid(z, 0, g.dx), y0 = centroid(z, 1, g.dx);
  z = run(solver, z, 300);
  // 30 time units: displacement [21, -15] length units. Central differences move a
  // well-resolved blob at the true speed to well under 0.1 %; 0.5 % of the displacement.
  CHECK(centroid(z, 0, g.dx) - x0 == Approx(21.0).epsilon(5e-3));
  CHECK(centroid(z, 1, g.dx) - y0 == Approx(-15.0).epsilon(5e-3));
  CHECK(z.maxCoeff() <= 15.0 * (1 + 1e-6));  // no growth without diffusion
}

TEST_CASE("pure diffusion keeps a centred blob symmetric", "[field]") {
  const Grid g{81, 81, 0.8};
  const FieldParams p{1.5, Vec2(0.0, 0.0)};
  Solver solver(g, p, 0.1);
  Frame z = run(solver, gaussian_blobs(g, {{40, 40, 20.0, 7, 7}}), 200);
  const double scale = z.abs().maxCoeff();
  CHECK((z - z.colwise().reverse()).abs().maxCoeff() < 1e-12 * scale);
  CHECK((z - z.rowwise().reverse()).abs().maxCoeff() < 1e-12 * scale);
  CHECK((z - z.transpose()).abs().maxCoeff() < 1e-12 * scale);
}

TEST_CASE("a step a single explicit update would blow up on stays bounded and accurate", "[field]") {
  const Grid g{160, 160, 0.8};
  const FieldParams p{1.0, Vec2(0.4, 0.3)};
  const double ts = 5.0;  // 100x the explicit limit dx^2/(4 theta) = 0.16
  Solver solver(g, p, ts);
  CHECK(solver.substeps() > 30);
  // A single forward-Euler step of this length amplifies the checkerboard mode by |1 - 8 ts/dx^2|.
  CHECK(std::abs(1.0 - 8.0 * p.theta * ts / (g.dx * g.dx)) > 10.0);
  const double A = 20.0, s0 = 6.0;
  const Vec2 c0(64 - 0.4 * 30, 64 - 0.3 * 30);
  Frame z = exact_gaussian(g, A, s0, c0, p, 0.0);
  z(80, 80) += 1.0;  // a sharp spike excites the stiff modes
  for (int k = 0; k < 6; ++k) solver.step(z);
  CHECK(z.maxCoeff() <= A);
  CHECK(z.minCoeff() > -1e-3);
  Frame ref = exact_gaussian(g, A, s0, c0, p, 30.0);
  // The spike (mass 1) has diffused over ~2*sqrt(2 theta t)=15 length units: < 0.01 per cell.
  CHECK((z - ref).block(40, 40, 80, 80).abs().maxCoeff() < 5e-3 * ref.maxCoeff() + 0.01);
}

TEST_CASE("the sub-step count follows the stability bound", "[field]") {
  const Grid g{50, 50, 0.8};
  Solver quick(g, FieldParams{1.0, Vec2(0.6, -0.8)}, 0.1);
  CHECK(quick.substeps() == 1);
  Solver slow(g, FieldParams{10.0, Vec2(0.6, -0.8)}, 0.1);
  CHECK(slow.substeps() == static_cast<int>(std::ceil(0.1 / (0.9 * Solver::stable_dt(g, slow.params())))));
  CHECK(slow.substep_dt() * slow.substeps() == Approx(0.1));
}

TEST_CASE("invalid solver parameters are rejected with a typed error", "[field]") {
  const Grid g{50, 50, 0.8};
  CHECK_THROWS_AS(Solver(g, FieldParams{-1.0, Vec2(0, 0)}, 0.1), ParameterError);
  CHECK_THROWS_AS(Solver(g, FieldParams{NAN, Vec2(0, 0)}, 0.1), ParameterError);
  CHECK_THROWS_AS(Solver(g, FieldParams{1.0, Vec2(INFINITY, 0)}, 0.1), ParameterError);
  CHECK_THROWS_AS(Solver(g, FieldParams{1.0, Vec2(0, 0)}, 0.0), ParameterError);
  CHECK_THROWS_AS(Solver(Grid{0, 50, 0.8}, FieldParams{}, 0.1), ParameterError);
  CHECK_THROWS_AS(Solver(Grid{50, 50, -0.8}, FieldParams{}, 0.1), ParameterError);
  CHECK_THROWS_WITH(Solver(g, FieldParams{1e9, Vec2(0, 0)}, 1.0), Catch::Contains("sub-steps"));
}
