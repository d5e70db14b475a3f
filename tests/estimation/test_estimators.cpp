#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "common/errors.hpp"
#include "estimation/estimators.hpp"

using namespace adfield;

namespace {
const FormationParams kF{5};
constexpr double kDx = 0.8, kTs = 0.1;

// An exact solution of dz/dt = theta lap z - v.grad z: F(u) + theta t lapF(u) + (theta t)^2 / 2 lap^2 F(u),
// u = r - r0 - v t, for the quartic F(x, y) = 20 - 0.1 x^2 - 0.06 y^2 + 0.002 x^2 y + 0.0004 x^4
// (lap F = -0.32 + 0.004 y + 0.0048 x^2, lap^2 F = 0.0096, lap^3 F = 0).
struct QuarticPlume {
  double theta;
  Vec2 v, r0;
  double operator()(const Vec2& r, double t) const {
    const Vec2 u = r - r0 - v * t;
    const double x = u.x(), y = u.y(), k = theta * t;
    const double F = 20 - 0.1 * x * x - 0.06 * y * y + 0.002 * x * x * y + 0.0004 * x * x * x * x;
    const double lapF = -0.32 + 0.004 * y + 0.0048 * x * x;
    return F + k * lapF + 0.5 * k * k * 0.0096;
  }
};

// A drifting, spreading isotropic Gaussian, exact in free space: variance s^2 + 2 theta t,
// amplitude A s^2 / (s^2 + 2 theta t), centre c + v t.
struct GaussianPlume {
  double A, s2, theta;
  Vec2 v, c;
  double var(double t) const { return s2 + 2 * theta * t; }
  double operator()(const Vec2& r, double t) const {
    return A * s2 / var(t) * std::exp(-(r - c - v * t).squaredNorm() / (2 * var(t)));
  }
  FilterSnapshot snapshot(const Vec2& r, double t) const {
    const double z = (*this)(r, t), w = var(t);
    const Vec2 d = r - c - v * t;
    FilterSnapshot s;
    s.z = z;
    s.g = -z * d / w;
    s.hess = z * (d * d.transpose() / (w * w) - Eigen::Matrix2d::Identity() / w);
    return s;
  }
};

// The formation follows the plume with a lag and a small square wiggle, as the DQN does on a peak.
Vec2 follow(const Vec2& start, const Vec2& v, int k) {
  const Vec2 drift = v * (k * kTs);
  const double a = 2.0 * kDx * ((k / 7) % 2 ? 1 : -1), b = 1.5 * kDx * ((k / 11) % 2 ? 1 : -1);
  return Vec2(std::round((start.x() + drift.x()) / kDx) * kDx + a, std::round((start.y() + drift.y()) / kDx) * kDx + b);
}

template <typename Plume>
Track record(const Plume& z, int steps, const Vec2& start, const Vec2& v, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto off = robot_offsets(kF, kDx);
  Track t;
  for (int k = 0; k < steps; ++k) {
    const Vec2 c = follow(start, v, k);
    std::array<double, 4> p{};
    for (int i = 0; i < 4; ++i)
      p[static_cast<size_t>(i)] = z(c + off[static_cast<size_t>(i)], k * kTs) + sigma * n(rng);
    t.push(c, Vec2::Zero(), p, FilterSnapshot{});
  }
  return t;
}
}  // namespace

TEST_CASE("the spacetime model is exact for a heat-advected polynomial", "[estimation]") {
  const QuarticPlume z{1.2, Vec2(0.6, -0.8), Vec2(30, 40)};
  const Track t = record(z, 90, z.r0, z.v, 0.0, 1);
  EstimatorParams p;  // degree 5 >= 4: the true (theta, v) leaves no residual
  const double at_truth = spacetime_rss(t, 0, 89, kTs, kF, kDx, p, z.theta, z.v);
  const double off_truth = spacetime_rss(t, 0, 89, kTs, kF, kDx, p, z.theta, z.v + Vec2(0.05, 0));
  INFO("rss at the truth " << at_truth << ", v off by 0.05: " << off_truth);
  CHECK(at_truth < 1e-16 * 360 * 400);  // round-off of values ~20 over 360 samples
  CHECK(off_truth > 1e6 * at_truth);
  const WindowEstimate e = estimate_spacetime(t, 0, 89, kTs, kF, kDx, 0.0, p, 0.8, Vec2(0.5, -0.6));
  CHECK(e.accepted);
  CHECK((e.v - z.v).norm() < 1e-4);
  CHECK(e.theta == Approx(z.theta).epsilon(1e-3));
}

TEST_CASE("the spacetime fit's Jacobian matches central differences of its residual", "[estimation]") {
  // Variable projection's derivative (the search's) against the residual vector differenced, at
  // points off the optimum (where the second term of the derivative matters) and at theta = 0.
  const GaussianPlume z{20.0, 64.0, 1.0, Vec2(0.6, -0.8), Vec2(40, 40)};
  const Track t = record(z, 90, z.c + Vec2(2, 1), z.v, 0.1, 4);
  const EstimatorParams p;
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(1.0, 0.6, -0.8), Eigen::Vector3d(0.4, -0.3, 0.2),
                                   Eigen::Vector3d(2.2, 1.1, 0.5), Eigen::Vector3d(0.0, 0.2, 0.1)}) {
    Eigen::MatrixXd J;
    const Eigen::VectorXd r = spacetime_residuals(t, 0, 89, kTs, kF, kDx, p, x(0), x.tail<2>(), &J);
    REQUIRE(J.rows() == r.size());
    REQUIRE(J.cols() == 3);
    CHECK(r.squaredNorm() == Approx(spacetime_rss(t, 0, 89, kTs, kF, kDx, p, x(0), x.tail<2>())).epsilon(1e-12));
    for (int j = 0; j < 3; ++j) {
      const double h = 1e-5;
      Eigen::Vector3d xp = x, xm = x;
      xp(j) += h, xm(j) -= h;
      const Eigen::VectorXd fd = (spacetime_residuals(t, 0, 89, kTs, kF, kDx, p, xp(0), xp.tail<2>()) -
                                  spacetime_residuals(t, 0, 89, kTs, kF, kDx, p, xm(0), xm.tail<2>())) /
                                 (2 * h);
      INFO("x " << x.transpose() << " column " << j << ": |J| " << J.col(j).norm() << " |J - fd| "
                << (J.col(j) - fd).norm());
      CHECK(J.col(j).norm() > 1e-3);
      CHECK((J.col(j) - fd).norm() < 1e-5 * J.col(j).norm());
    }
  }
}

TEST_CASE("spacetime and peak recover v and theta of a drifting Gaussian plume", "[estimation]") {
  // s = 8 length (10 cells), theta 1, |v| 1: field-1's blobs in free space.
  const GaussianPlume z{20.0, 64.0, 1.0, Vec2(0.6, -0.8), Vec2(40, 40)};
  const EstimatorParams p;
  for (std::uint64_t seed : {1, 2, 3}) {
    const Track t = record(z, 90, z.c + Vec2(2, 1), z.v, 0.1, seed);
    const WindowEstimate st = estimate_spacetime(t, 0, 89, kTs, kF, kDx, 0.1, p, NAN, Vec2::Constant(NAN));
    INFO("seed " << seed << " spacetime v " << st.v.transpose() << " theta " << st.theta << " " << st.reason);
    CHECK(st.accepted);
    // Tolerances: the targets of the identification issue (|dv| <= 0.05, theta within 10 %).
    CHECK((st.v - z.v).norm() < 0.05);
    CHECK(st.theta == Approx(z.theta).epsilon(0.10));
  }
  // The peak estimator from exact local derivatives. With the centre on the moving maximum the
  // peak moves at v and d z_peak / dt = theta L exactly: only the trapezoid rule's error remains.
  Track on, off;
  for (int k = 0; k < 60; ++k) {
    const Vec2 c = z.c + z.v * (k * kTs);
    on.push(c, Vec2::Zero(), {}, z.snapshot(c, k * kTs));
    const Vec2 w = follow(z.c + Vec2(2, 1), z.v, k);
    off.push(w, Vec2::Zero(), {}, z.snapshot(w, k * kTs));
  }
  const WindowEstimate pk = estimate_peak(on, 0, 59, kTs, p);
  INFO("peak v " << pk.v.transpose() << " theta " << pk.theta << " " << pk.reason);
  CHECK(pk.accepted);
  CHECK((pk.v - z.v).norm() < 1e-9);
  CHECK(pk.theta == Approx(z.theta).epsilon(1e-3));
  // Off the maximum (2-3 length units, against a width of 8) the quadratic model's Newton step
  // misplaces the peak: measured |dv| 0.0017, theta +14 %.
  const WindowEstimate pw = estimate_peak(off, 0, 59, kTs, p);
  INFO("peak off the maximum v " << pw.v.transpose() << " theta " << pw.theta);
  CHECK((pw.v - z.v).norm() < 0.01);
  CHECK(pw.theta == Approx(z.theta).epsilon(0.2));
}

TEST_CASE("eq21 is the centre's displacement over the window, gated on sitting at a peak", "[estimation]") {
  Track t;
  const FilterSnapshot on_peak{15.0, Vec2(0.1, 0), Eigen::Matrix2d::Zero()};
  for (int k = 0; k <= 50; ++k) t.push(Vec2(10 + 0.8 * (k / 10), 20), Vec2::Zero(), {}, on_peak);
  EstimatorParams p;
  const WindowEstimate e = estimate_eq21(t, 0, 50, kTs, p);
  CHECK(e.accepted);
  CHECK(e.v.x() == Approx(5 * 0.8 / (50 * kTs)));  // 5 cells in 50 steps: quantised to dx / (M ts)
  CHECK(e.v.y() == 0.0);
  CHECK_FALSE(e.has_theta());
  for (auto& s : t.filter) s.z = 5.0;  // below z_min: not on a peak
  const WindowEstimate low = estimate_eq21(t, 0, 50, kTs, p);
  CHECK_FALSE(low.accepted);
  CHECK(low.reason.find("not on a peak") != std::string::npos);
}

TEST_CASE("the gate refuses what the evidence does not support", "[estimation]") {
  const EstimatorParams p;
  // Noise only: no plume to follow, so the fit cannot pin v down.
  const auto nothing = [](const Vec2&, double) { return 0.0; };
  const Track t = record(nothing, 90, Vec2(30, 30), Vec2(0.5, 0.5), 0.1, 4);
  const WindowEstimate e = estimate_spacetime(t, 0, 89, kTs, kF, kDx, 0.1, p, NAN, Vec2::Constant(NAN));
  INFO(e.reason);
  CHECK_FALSE(e.accepted);
  CHECK_FALSE(e.reason.empty());
  // Too short a window.
  const WindowEstimate s = estimate_spacetime(t, 0, 10, kTs, kF, kDx, 0.1, p, NAN, Vec2::Constant(NAN));
  CHECK_FALSE(s.accepted);
  CHECK(s.reason.find("need") != std::string::npos);
  // Bounds.
  WindowEstimate fast;
  fast.v = Vec2(9, 0);
  CHECK_FALSE(within_bounds(fast, p));
  CHECK(fast.reason.find("v_max") != std::string::npos);
  // A theta below 0.1 (a search run down its lower wall, docs/recon.md) is refused; 0.1 is not.
  WindowEstimate still;
  still.v = Vec2(0.5, 0.1);
  still.theta = 0.03;
  CHECK_FALSE(within_bounds(still, p));
  CHECK(still.reason.find("outside [0.1, 20]") != std::string::npos);
  still.theta = 0.1;
  CHECK(within_bounds(still, p));
  CHECK_THROWS_AS(estimate_peak(t, 50, 200, kTs, p), ParameterError);
  EstimatorParams bad;
  bad.degree = 9;
  CHECK_THROWS_AS(bad.validate("test"), ParameterError);
  CHECK_THROWS_AS(parse_method("--estimator", "kalman"), UsageError);
  CHECK(parse_method("--estimator", "rls-joint") == Method::rls_joint);
}

TEST_CASE("combined estimates are the median over accepted windows", "[estimation]") {
  std::vector<WindowEstimate> es(4);
  const double vx[] = {0.60, 0.62, 3.0, 0.10};
  for (size_t i = 0; i < 4; ++i) {
    es[i].method = Method::spacetime;
    es[i].v = Vec2(vx[i], -0.8);
    es[i].theta = 1.0 + 0.1 * static_cast<double>(i);
    es[i].accepted = i < 3;  // the last one failed its gate and never counts
  }
  const Combined c = combine_final(es, Method::spacetime);
  CHECK(c.windows == 3);
  CHECK(c.v.x() == Approx(0.62));  // the outlier 3.0 does not move the median
  CHECK(c.theta == Approx(1.1));
  CHECK_FALSE(combine_final(es, Method::peak).has_v);
  // RLS rows: the latest accepted one.
  es[0].method = es[1].method = Method::rls_joint;
  CHECK(combine_final(es, Method::rls_joint).v.x() == Approx(0.62));
}

TEST_CASE("the spacetime fit's standard error of v matches its scatter over noise draws", "[estimation]") {
  // Where the model is exact, the Gauss-Newton standard error should describe the estimate's
  // spread over independent noise draws (a second, Monte-Carlo, estimate of the same quantity).
  const QuarticPlume z{1.0, Vec2(0.6, -0.8), Vec2(30, 40)};
  const EstimatorParams p;
  double sq = 0, std_sum = 0;
  const int draws = 24;
  for (int s = 0; s < draws; ++s) {
    const Track t = record(z, 90, z.r0, z.v, 0.3, 100 + s);
    const WindowEstimate e = estimate_spacetime(t, 0, 89, kTs, kF, kDx, 0.3, p, 1.0, z.v);
    sq += (e.v - z.v).squaredNorm() / 2;  // per component
    std_sum += e.v_std;
  }
  const double scatter = std::sqrt(sq / draws), claimed = std_sum / draws;
  INFO("rms error per component " << scatter << ", mean standard error (larger component) " << claimed);
  // v_std reports the larger component's error, so it may exceed the per-component rms; a factor
  // of two either way still catches a Jacobian that is off by an order (24 draws: ~15 % sampling error).
  CHECK(claimed > 0.5 * scatter);
  CHECK(claimed < 2.0 * scatter);
}
