#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>
#include <cmath>

#include "estimation/kalman.hpp"
#include "sensing/formation.hpp"

using namespace adfield;

namespace {
// z(x, y) = c + gx x + gy y + 1/2 (hxx x^2 + 2 hxy x y + hyy y^2), x, y in length units.
struct Quadratic {
  double c, gx, gy, hxx, hxy, hyy;
  double operator()(const Vec2& r) const {
    return c + gx * r.x() + gy * r.y() + 0.5 * (hxx * r.x() * r.x() + 2 * hxy * r.x() * r.y() + hyy * r.y() * r.y());
  }
  Vec2 grad(const Vec2& r) const { return Vec2(gx + hxx * r.x() + hxy * r.y(), gy + hxy * r.x() + hyy * r.y()); }
};

std::array<double, 4> sample(const Quadratic& q, const FormationParams& f, double dx, const Vec2& centre,
                             std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::array<double, 4> p{};
  const auto d = robot_offsets(f, dx);
  for (int i = 0; i < 4; ++i) p[static_cast<size_t>(i)] = q(centre + d[static_cast<size_t>(i)]) + sigma * n(rng);
  return p;
}
}  // namespace

TEST_CASE("on a linear field the filter's gradient is exact up to noise", "[estimation]") {
  const FormationParams f{5};
  const double dx = 0.8, sigma = 0.1;
  const Quadratic q{10.0, 0.7, -0.4, 0, 0, 0};
  FilterParams fp;
  fp.sigma = sigma;
  CooperativeKF kf(fp, f, dx);
  std::mt19937_64 rng(7);
  Vec2 c(30 * dx, 40 * dx);
  kf.init(sample(q, f, dx, c, rng, sigma));
  // One measurement gives the gradient with std sigma / (2 h dx) = 0.0125 per component.
  CHECK((kf.gradient() - Vec2(0.7, -0.4)).cwiseAbs().maxCoeff() < 4 * 0.0125);
  double worst = 0;
  for (int k = 1; k <= 200; ++k) {
    const Vec2 delta = Vec2(k % 3 == 0 ? dx : 0.0, k % 2 == 0 ? -dx : dx);
    c += delta;
    kf.predict(delta, 0.1, 0.0, Vec2::Zero());
    kf.update(sample(q, f, dx, c, rng, sigma));
    if (k > 20) worst = std::max(worst, (kf.gradient() - Vec2(0.7, -0.4)).cwiseAbs().maxCoeff());
  }
  // Filtering averages several measurements, so 4 single-shot stds bound every step.
  CHECK(worst < 4 * 0.0125);
  CHECK(kf.value() == Approx(q(c)).margin(4 * sigma / 2));
  CHECK(std::abs(kf.laplacian()) < 0.02);
}

TEST_CASE("on a quadratic field the four-robot Laplacian is exact", "[estimation]") {
  const FormationParams f{5};
  const double dx = 0.8, dr2 = 2 * (5 * dx) * (5 * dx);
  const Quadratic q{12.0, 0.3, 0.5, -0.21, 0.07, -0.13};
  std::mt19937_64 rng(1);
  const Vec2 c(10.0, 20.0);
  const auto p = sample(q, f, dx, c, rng, 0.0);
  // (sum p_i - 4 z_c) / dr^2 = hxx + hyy exactly on a quadratic, whatever the cross term.
  CHECK(laplacian_from_robots(p, q(c), dr2) == Approx(-0.34).margin(1e-12));

  // The filter, moving over the same noiseless field, converges to the true value, gradient and
  // Laplacian: the moves separate z_c from the curvature term the four robots confound.
  FilterParams fp;
  fp.sigma = 1e-3;
  CooperativeKF kf(fp, f, dx);
  Vec2 r = c;
  kf.init(sample(q, f, dx, r, rng, 0.0));
  for (int k = 1; k <= 300; ++k) {
    const Vec2 delta(((k / 7) % 2 ? 1.0 : -1.0) * dx, ((k / 5) % 2 ? 1.0 : -1.0) * dx);
    r += delta;
    kf.predict(delta, 0.1, 0.0, Vec2::Zero());
    kf.update(sample(q, f, dx, r, rng, 0.0));
  }
  CHECK(kf.laplacian() == Approx(-0.34).margin(0.01));
  CHECK(kf.value() == Approx(q(r)).margin(0.05));
  CHECK((kf.gradient() - q.grad(r)).norm() < 0.01);
  CHECK(kf.hessian()(0, 1) == Approx(0.07).margin(1e-3));
  CHECK(kf.hessian()(0, 0) == Approx(-0.21).margin(0.01));
  CHECK(kf.hessian()(1, 1) == Approx(-0.13).margin(0.01));
  CHECK(laplacian_from_robots(sample(q, f, dx, r, rng, 0.0), kf.value(), dr2) == Approx(kf.laplacian()).margin(0.01));
}

TEST_CASE("the filter covariance stays symmetric positive definite", "[estimation]") {
  const FormationParams f{5};
  FilterParams fp;
  CooperativeKF kf(fp, f, 0.8);
  const Quadratic q{5.0, 0.1, 0.2, -0.1, 0.0, -0.2};
  std::mt19937_64 rng(3);
  Vec2 r(30, 30);
  kf.init(sample(q, f, 0.8, r, rng, 0.1));
  for (int k = 0; k < 2000; ++k) {
    const Vec2 delta = k % 50 < 25 ? Vec2(0.8, 0) : Vec2(0, 0);  // moves and long stays
    r += delta;
    kf.predict(delta, 0.1, 1.0, Vec2(0.6, -0.8));
    kf.update(sample(q, f, 0.8, r, rng, 0.1));
    const auto& P = kf.covariance();
    REQUIRE((P - P.transpose()).cwiseAbs().maxCoeff() == 0.0);
    REQUIRE(Eigen::SelfAdjointEigenSolver<CooperativeKF::Mat>(P).eigenvalues().minCoeff() > 0.0);
  }
}
