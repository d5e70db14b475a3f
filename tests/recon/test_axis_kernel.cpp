// The axis propagator's powers in closed form (lib/recon/axis_kernel.*): against Eigen's matrix
// exponential of k T, the Skellam distribution against the Poisson convolution it is, and the
// factor vectors against the binary powers'.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "recon/axis_kernel.hpp"
#include "recon/axis_powers.hpp"
#include "recon/factor_vectors.hpp"
#include "recon/propagator.hpp"
#include "recon/smoother.hpp"

using namespace adfield;
using Mat = Eigen::MatrixXd;

namespace {
Mat tridiagonal(int n, double lower, double upper) {
  Mat T = Mat::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    T(i, i) = -(lower + upper);
    if (i > 0) T(i, i - 1) = lower;
    if (i + 1 < n) T(i, i + 1) = upper;
  }
  return T;
}

// P(Pois(a) - Pois(b) = q) summed term by term in logs.
double skellam_direct(double a, double b, int q) {
  double s = 0.0;
  for (int m = std::max(0, -q); m < 4000; ++m) {
    const int n = m + q;
    s += std::exp(-a - b + n * std::log(a) - std::lgamma(n + 1.0) + m * std::log(b) - std::lgamma(m + 1.0));
  }
  return s;
}
}  // namespace

TEST_CASE("closed-form powers of the axis propagator equal exp(k T)", "[recon][smoother]") {
  // (n, l, u): drift either way (rho below and above 1), none, a cell Peclet number near 2
  // (l / u = 39), and a spread that reaches both rings many times (images beyond the nearest).
  struct Case {
    int n;
    double l, u;
  };
  for (const Case& c : {Case{30, 0.19, 0.12}, Case{30, 0.12, 0.19}, Case{25, 0.15, 0.15}, Case{40, 0.39, 0.01},
                        Case{40, 0.01, 0.39}, Case{12, 3.4, 2.8}}) {
    const AxisKernel K(c.n, c.l, c.u);
    const Mat T = tridiagonal(c.n, c.l, c.u);
    for (int k : {0, 1, 2, 7, 40, 150}) {
      const Mat want = (static_cast<double>(k) * T).exp();
      const Mat got = K.power(k);
      INFO("n " << c.n << " l " << c.l << " u " << c.u << " k " << k);
      CHECK((got - want).cwiseAbs().maxCoeff() <= 1e-13);
    }
  }
}

TEST_CASE("the closed form's Skellam distribution is the Poisson difference", "[recon][smoother]") {
  const AxisKernel K(50, 0.21, 0.09);
  for (int k : {1, 13, 300}) {
    const Skellam h = K.skellam(k);
    const double a = k * 0.21, b = k * 0.09;
    double sum = 0, mean = 0, var = 0;
    for (size_t i = 0; i < h.p.size(); ++i) {
      const double q = h.lo + static_cast<double>(i);
      sum += h.p[i];
      mean += q * h.p[i];
    }
    for (size_t i = 0; i < h.p.size(); ++i) {
      const double q = h.lo + static_cast<double>(i) - mean;
      var += q * q * h.p[i];
    }
    CHECK(sum == Approx(1.0).epsilon(1e-14));
    CHECK(mean == Approx(a - b).epsilon(1e-12));
    CHECK(var == Approx(a + b).epsilon(1e-12));
    for (int q : {-3, 0, 2, static_cast<int>(a - b) + 5})
      CHECK(h.at(q) == Approx(skellam_direct(a, b, q)).epsilon(1e-11));
  }
  CHECK(K.skellam(0).at(0) == 1.0);
  CHECK(K.skellam(0).at(1) == 0.0);
}

TEST_CASE("closed-form factor vectors equal the binary powers' and hold only where they apply", "[recon][smoother]") {
  const Grid g{60, 40, 0.8};
  const FieldParams fp{0.9, Vec2(0.5, -1.1)};
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> step(0, 260);
  std::uniform_real_distribution<double> pos(0.0, 59.0);
  std::vector<FactorKey> keys;
  for (int i = 0; i < 80; ++i) keys.push_back(FactorKey{step(rng), i % 9 == 0 ? std::floor(pos(rng)) : pos(rng)});
  keys.push_back(FactorKey{17, 0.0});   // on the ring: nothing
  keys.push_back(FactorKey{17, 59.0});  // the far ring
  keys.push_back(FactorKey{17, 58.5});  // half on the ring
  for (bool rows : {true, false}) {
    const int n = rows ? g.rows - 2 : g.cols - 2;
    std::vector<FactorKey> ks;
    for (const FactorKey& q : keys) ks.push_back(FactorKey{q.k, std::min(q.pos, n + 1.0)});
    AxisPowers closed = AxisPowers::make(g, 0.1, rows, fp);
    REQUIRE(closed.kernel);
    Mat a(n, static_cast<Eigen::Index>(ks.size())), b(n, static_cast<Eigen::Index>(ks.size()));
    closed.fill(ks, n, a);
    std::vector<Mat> bins;
    fill_factors(bins, rows ? Propagator::row_step(g, fp, 0.1) : Propagator::col_step(g, fp, 0.1), ks, n, b);
    CHECK((a - b).cwiseAbs().maxCoeff() <= 1e-14);
    CHECK(a.col(static_cast<Eigen::Index>(ks.size()) - 3).cwiseAbs().maxCoeff() == 0.0);
    CHECK((closed.power(123) -
           matrix_power(rows ? Propagator::row_step(g, fp, 0.1) : Propagator::col_step(g, fp, 0.1), 123))
              .cwiseAbs()
              .maxCoeff() <= 1e-14);
  }
  // A cell Peclet number of 2 or more (|v| dx / theta: 1.0 x 0.8 / 0.4 = 2) leaves the upper
  // diagonal at zero or below: the binary powers.
  const FieldParams steep{0.4, Vec2(1.0, -0.2)};
  const AxisPowers rows = AxisPowers::make(g, 0.1, true, steep), cols = AxisPowers::make(g, 0.1, false, steep);
  CHECK(!rows.kernel);
  CHECK(rows.step == Propagator::row_step(g, steep, 0.1));
  CHECK(cols.kernel);
  CHECK(!AxisKernel::applies(0.3, 0.0));
  CHECK(!AxisKernel::applies(0.3, -0.1));
  CHECK_THROWS(AxisKernel(10, 0.3, -0.1));
}

TEST_CASE("the smoother with the binary powers everywhere gives the closed form's answer", "[recon][smoother]") {
  const Grid g{14, 12, 0.8};
  const FieldParams fp{0.9, Vec2(0.4, -0.6)};
  SmootherParams closed, binary;
  closed.fit = binary.fit = false;
  binary.closed_form_powers = false;
  Smoother a(g, 0.1, 0.2, closed), b(g, 0.1, 0.2, binary);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(1.0, 10.5), val(-2.0, 5.0);
  for (Smoother* s : {&a, &b}) s->set_field_params(fp);
  for (int k = 0; k <= 40; k += 3) {
    const std::vector<Vec2> p{Vec2(pos(rng), pos(rng)), Vec2(pos(rng), pos(rng))};
    const std::vector<double> y{val(rng), val(rng)};
    a.add(k, p, y);
    b.add(k, p, y);
  }
  const Frame ma = a.mean(45), mb = b.mean(45);
  CHECK(ma.abs().maxCoeff() > 0.1);
  CHECK((ma - mb).abs().maxCoeff() <= 1e-12 * ma.abs().maxCoeff());
  CHECK((a.variance_exact(45) - b.variance_exact(45)).abs().maxCoeff() <= 1e-12);
  CHECK(std::abs(a.log_marginal_likelihood() - b.log_marginal_likelihood()) <= 1e-10);
  CHECK(!AxisPowers::make(g, 0.1, true, fp, false).kernel);
  CHECK(AxisPowers::make(g, 0.1, true, fp).kernel);
}
