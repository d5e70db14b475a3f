// The smoother's parts on their own (lib/recon: kernel, factor_vectors, subset, axis_powers,
// prior_fit), each against a second method: a direct product, a dense Gaussian density. The
// searches and the parameter uncertainty are in test_marginal.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <random>

#include <Eigen/Dense>

#include "recon/axis_powers.hpp"
#include "recon/factor_vectors.hpp"
#include "recon/kernel.hpp"
#include "recon/prior_fit.hpp"
#include "recon/propagator.hpp"
#include "recon/subset.hpp"

using namespace adfield;
using Mat = Eigen::MatrixXd;

namespace {
// A random measurement set: `steps` steps of `per` measurements on an n x n interior.
struct Problem {
  std::vector<SmootherMeasurement> meas;
  std::vector<FactorKey> rows, cols;
};
Problem random_problem(int steps, int per, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> pos(0.0, n + 1.0), val(-1.0, 3.0);
  Problem p;
  for (int k = 0; k < steps; ++k)
    for (int i = 0; i < per; ++i) {
      p.rows.push_back(FactorKey{k, pos(rng)});
      p.cols.push_back(FactorKey{k, pos(rng)});
      p.meas.push_back(
          SmootherMeasurement{k, static_cast<int>(p.rows.size()) - 1, static_cast<int>(p.cols.size()) - 1, val(rng)});
    }
  return p;
}

// Measurements of f(row, col) at one step (k = 0: the factor vectors are unit vectors) on the
// lattice of every dr-th row and dc-th column of an n x n interior, and the subset's likelihood
// per measurement under a prior computed directly (the kernels of l_r and l_c).
struct Lattice {
  int n;
  FitSubset s;
  Mat Ur, Wc;
  double lml(const SmootherPrior& pr, double sigma2, double nugget) const {
    Mat KV, Pr, Pc, sr(n, long(s.rf.size())), sc(n, long(s.cf.size()));
    for (size_t i = 0; i < s.rf.size(); ++i) sr.col(long(i)) = Ur.col(s.rf[i]);
    for (size_t i = 0; i < s.cf.size(); ++i) sc.col(long(i)) = Wc.col(s.cf[i]);
    gram(se_kernel(n, pr.length), sr, KV, Pr);
    gram(se_kernel(n, pr.col_length()), sc, KV, Pc);
    const double a2 = pr.amplitude * pr.amplitude;
    return subset_likelihood(s, Pr, Pc, a2, sigma2 + pr.model_sd * pr.model_sd + nugget * a2, 0.0, nullptr) / s.size();
  }
};
Lattice lattice(int n, int dr, int dc, const std::function<double(int, int)>& f) {
  std::vector<SmootherMeasurement> meas;
  std::vector<FactorKey> rows, cols;
  for (int i = 1; i <= n; i += dr)
    for (int c = 1; c <= n; c += dc) {
      rows.push_back({0, double(i)});
      cols.push_back({0, double(c)});
      meas.push_back({0, int(rows.size()) - 1, int(cols.size()) - 1, f(i, c)});
    }
  Lattice out{n, make_fit_subset(meas, rows, cols, 300), Mat(), Mat()};
  const Mat U = Mat::Identity(n, n);
  out.Ur.resize(n, static_cast<Eigen::Index>(rows.size()));
  out.Wc.resize(n, static_cast<Eigen::Index>(cols.size()));
  for (size_t i = 0; i < rows.size(); ++i) out.Ur.col(long(i)) = U.col(long(rows[i].pos) - 1);
  for (size_t i = 0; i < cols.size(); ++i) out.Wc.col(long(i)) = U.col(long(cols[i].pos) - 1);
  return out;
}
}  // namespace

TEST_CASE("the SE kernel and its Gram products match their definitions", "[recon][smoother]") {
  const Mat K = se_kernel(7, 2.5);
  CHECK(K(0, 0) == 1.0);
  CHECK(K(2, 5) == Approx(std::exp(-9.0 / (2 * 2.5 * 2.5))).epsilon(1e-15));
  CHECK((K - K.transpose()).norm() == 0.0);
  const Mat V = Mat::Random(7, 4);
  Mat KV, P;
  gram(K, V, KV, P);
  CHECK((KV - K * V).norm() < 1e-13);
  CHECK((P - V.transpose() * K * V).norm() < 1e-12);
}

TEST_CASE("the kernel's factor and its Gram matrix match the kernel's", "[recon][smoother]") {
  // Lengths of 3, 6 and 12 cells on field-1's 98 interior cells: the factor's rank falls with the
  // length (the SE kernel's spectrum decays faster), and F F^T stays within 1e-13 of K.
  int last_rank = 99;
  for (double len : {3.0, 6.0, 12.0}) {
    INFO("length " << len);
    const Mat K = se_kernel(98, len);
    const Mat F = kernel_factor(K);
    CHECK(F.rows() == 98);
    CHECK(F.cols() < last_rank);
    last_rank = static_cast<int>(F.cols());
    CHECK((K - F * F.transpose()).cwiseAbs().maxCoeff() < 1e-13);
    const Mat V = Mat::Random(98, 40);
    Mat KV, P, FV, Pf;
    gram(K, V, KV, P);
    factor_gram(F, V, FV, Pf);
    CHECK((FV - F.transpose() * V).norm() < 1e-12);
    CHECK((Pf - P).cwiseAbs().maxCoeff() < 1e-11 * P.cwiseAbs().maxCoeff());
    CHECK((Pf - Pf.transpose()).norm() == 0.0);  // both triangles
  }
  CHECK(last_rank < 49);
  // A looser trace tolerance gives a lower rank and a larger, still positive semi-definite,
  // remainder.
  const Mat K = se_kernel(50, 4.0);
  const Mat F = kernel_factor(K), G = kernel_factor(K, 1e-3);
  CHECK(G.cols() < F.cols());
  const Eigen::SelfAdjointEigenSolver<Mat> rest(K - G * G.transpose());
  CHECK(rest.eigenvalues().minCoeff() > -1e-12);
  CHECK((K - G * G.transpose()).trace() <= 1e-3 * K.trace() * (1 + 1e-12));
}

TEST_CASE("factor vectors by binary powers equal (A^k)^T e by repeated products", "[recon][smoother]") {
  const Grid g{14, 14, 1.0};
  const Propagator prop(g, FieldParams{0.8, Vec2(0.5, -0.3)}, 0.1);
  const int n = g.rows - 2;
  // Integer, fractional and boundary-ring positions; steps with many bits set and k = 0.
  const std::vector<FactorKey> keys{{0, 3.0}, {1, 4.25}, {7, 1.0}, {13, 12.5}, {21, 0.0}, {21, 13.0}, {31, 6.5}};
  std::vector<Mat> bins;
  Mat U(n, static_cast<Eigen::Index>(keys.size()));
  fill_factors(bins, prop.row_step(), keys, n, U);
  for (size_t i = 0; i < keys.size(); ++i) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
    const int i0 = static_cast<int>(std::floor(keys[i].pos));
    const double w = keys[i].pos - i0;
    if (i0 >= 1 && i0 <= n) e(i0 - 1) += 1 - w;
    if (w > 0 && i0 + 1 >= 1 && i0 + 1 <= n) e(i0) += w;
    for (int s = 0; s < keys[i].k; ++s) e = prop.row_step().transpose() * e;
    CHECK((U.col(static_cast<Eigen::Index>(i)) - e).norm() <= 1e-12 * std::max(1.0, e.norm()));
  }
  CHECK(U.col(4).norm() == 0.0);  // the ring reads 0
  CHECK(bins.size() == 5);        // powers up to 2^4 for k = 31
  // A^k from those powers is matrix_power's, bit for bit, within them (k = 21, 31) and beyond
  // them (k = 300 squares on); k = 0 is the identity.
  for (int k : {0, 1, 21, 31, 300})
    CHECK(power_from_bins(bins, prop.row_step(), k) == matrix_power(prop.row_step(), k));
  CHECK(bins.size() == 9);
  // ... and against repeated products.
  Mat a = Mat::Identity(n, n);
  for (int s = 0; s < 37; ++s) a = a * prop.row_step();
  CHECK((power_from_bins(bins, prop.row_step(), 37) - a).cwiseAbs().maxCoeff() <= 1e-13);
}

TEST_CASE("the fit subset takes every q-th step and indexes its factors", "[recon][smoother]") {
  const Problem p = random_problem(40, 4, 10, 3);                   // m = 160
  const FitSubset s = make_fit_subset(p.meas, p.rows, p.cols, 50);  // q = 4: steps 0, 4, ..., 36
  REQUIRE(s.size() == 40);
  for (int j = 0; j < s.size(); ++j) {
    const SmootherMeasurement& m = p.meas[static_cast<size_t>(s.subset[static_cast<size_t>(j)])];
    CHECK(m.k % 4 == 0);
    CHECK(s.rf[static_cast<size_t>(s.lr[static_cast<size_t>(j)])] == m.rf);
    CHECK(s.cf[static_cast<size_t>(s.lc[static_cast<size_t>(j)])] == m.cf);
    CHECK(s.y[static_cast<size_t>(j)] == m.y);
  }
  CHECK(make_fit_subset(p.meas, p.rows, p.cols, 500).size() == 160);  // q = 1: all
}

TEST_CASE("the subset likelihood equals a dense Gaussian log density", "[recon][smoother]") {
  const double memory = GENERATE(0.0, 3.0);  // 0: never forgets; 3 steps: S .* exp(-|k - k'| / 3)
  INFO("memory " << memory);
  const int n = 10;
  const Problem p = random_problem(6, 3, n, 5);
  const FitSubset s = make_fit_subset(p.meas, p.rows, p.cols, 100);
  const int nr = static_cast<int>(s.rf.size()), nc = static_cast<int>(s.cf.size());
  const Mat Vr = Mat::Random(n, nr), Vc = Mat::Random(n, nc);
  Mat KV, Pr, Pc;
  gram(se_kernel(n, 3.0), Vr, KV, Pr);
  gram(se_kernel(n, 3.0), Vc, KV, Pc);
  const double a2 = 2.5, nv = 0.3;
  Mat alpha;
  const double lml = subset_likelihood(s, Pr, Pc, a2, nv, memory, &alpha);
  // Second method: the full covariance, Eigen's LLT, the density written out.
  const int m = s.size();
  Mat S(m, m);
  Eigen::VectorXd y(m);
  for (int j = 0; j < m; ++j) {
    y(j) = s.y[static_cast<size_t>(j)];
    for (int l = 0; l < m; ++l)
      S(j, l) =
          a2 * Pr(s.lr[static_cast<size_t>(j)], s.lr[static_cast<size_t>(l)]) *
              Pc(s.lc[static_cast<size_t>(j)], s.lc[static_cast<size_t>(l)]) *
              (memory > 0 ? std::exp(-std::abs(s.k[static_cast<size_t>(j)] - s.k[static_cast<size_t>(l)]) / memory)
                          : 1.0) +
          (j == l ? nv : 0.0);
  }
  REQUIRE(s.k.front() < s.k.back());  // the memory has lags to act on
  const Eigen::LLT<Mat> llt(S);
  const Eigen::VectorXd a = llt.solve(y);
  const double logdet = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  CHECK(lml == Approx(-0.5 * y.dot(a) - 0.5 * logdet - 0.5 * m * std::log(2 * M_PI)).epsilon(1e-10));
  CHECK((alpha.col(0) - a).norm() < 1e-9 * a.norm());
  // Not positive definite: -inf, not a crash.
  CHECK(subset_likelihood(s, Pr, Pc, -a2, 0.0, 0.0, nullptr) == -std::numeric_limits<double>::infinity());
}

TEST_CASE("the subset likelihood reusing an axis's Gram matrix is eval's, bit for bit", "[recon][smoother]") {
  const Grid g{12, 14, 0.8};  // rows and columns of different lengths
  const Problem p = random_problem(30, 3, 10, 11);
  const FitSubset s = make_fit_subset(p.meas, p.rows, p.cols, 60);
  const Mat kr = kernel_factor(se_kernel(g.rows - 2, 3.0)), kc = kernel_factor(se_kernel(g.cols - 2, 3.0));
  const SubsetProblem fresh(g, 0.1, s, kr, kc, 4.0, 0.05, 0.0);
  SubsetProblem reusing(g, 0.1, s, kr, kc, 4.0, 0.05, 0.0);
  // The Laplace covariance's pattern: a point, its coordinate steps, and pairs of them.
  const FieldParams x0{0.9, Vec2(0.4, -0.3)};
  std::vector<FieldParams> points{x0};
  for (const Vec2& dv : {Vec2(0.01, 0), Vec2(-0.01, 0), Vec2(0, 0.01), Vec2(0, -0.01), Vec2(0.01, 0.01)})
    points.push_back(FieldParams{x0.theta, x0.v + dv});
  for (double dt : {0.02, -0.02}) points.push_back(FieldParams{x0.theta + dt, x0.v});
  points.push_back(FieldParams{x0.theta + 0.02, x0.v + Vec2(0.01, 0)});
  points.push_back(x0);  // again: everything from the cache
  for (const FieldParams& fp : points) {
    const double a = fresh.eval(fp), b = reusing.eval_reusing(fp);
    CHECK(std::isfinite(a));
    CHECK(a == b);
  }
  // The row part and the column part really differ in what they depend on: a change of v_y
  // alone moves the likelihood (so the column part is not taken from the cache by mistake).
  CHECK(reusing.eval_reusing(FieldParams{x0.theta, x0.v + Vec2(0, 0.3)}) != fresh.eval(x0));
}

TEST_CASE("axis powers kept across subsets give each subset's likelihood bit for bit", "[recon][smoother]") {
  const Grid g{12, 14, 0.8};
  const Problem p = random_problem(40, 3, 10, 12);
  // Two subsets of different steps (the fit's and a polish's), the larger one's steps reaching
  // further, so that the kept binary powers are extended after they were made.
  const FitSubset small = make_fit_subset(p.meas, p.rows, p.cols, 30),
                  large = make_fit_subset(p.meas, p.rows, p.cols, 120);
  const Mat kr = kernel_factor(se_kernel(g.rows - 2, 3.0)), kc = kernel_factor(se_kernel(g.cols - 2, 3.0));
  AxisPowersCache cache;
  const FieldParams x0{0.9, Vec2(0.4, -0.3)}, x1{1.3, Vec2(0.4, 0.2)};  // x1 shares x0's v_x only
  for (const FitSubset* s : {&small, &large, &small}) {
    const SubsetProblem fresh(g, 0.1, *s, kr, kc, 4.0, 0.05, 0.0);
    const SubsetProblem kept(g, 0.1, *s, kr, kc, 4.0, 0.05, 0.0, &cache);
    for (const FieldParams& fp : {x0, x1}) {
      Frame mean_fresh, mean_kept;
      const double a = fresh.eval(fp, 35, &mean_fresh), b = kept.eval(fp, 35, &mean_kept);
      CHECK(std::isfinite(a));
      CHECK(a == b);
      CHECK((mean_fresh == mean_kept).all());
    }
  }
  // Each axis's powers made once per (theta, v component): x0 and x1 differ in theta, so all four
  // are made at the first subset, and every later problem finds them.
  CHECK(cache.misses() == 4);
  CHECK(cache.hits() == 8);
  const std::shared_ptr<AxisPowers> row = cache.get(g, 0.1, true, x0);
  CHECK(cache.hits() == 9);
  CHECK(row->kernel);  // cell Peclet number 0.4 x 0.8 / 0.9 < 2: the closed form
  CHECK(row->step.size() == 0);
  // Where it does not hold (0.1, v_x = 1: 8), the one-step propagator and its binary powers.
  const FieldParams xf{0.1, Vec2(1.0, -0.3)};
  for (const FitSubset* s : {&small, &large}) {
    const SubsetProblem fresh(g, 0.1, *s, kr, kc, 4.0, 0.05, 0.0);
    const SubsetProblem kept(g, 0.1, *s, kr, kc, 4.0, 0.05, 0.0, &cache);
    CHECK(fresh.eval(xf) == kept.eval(xf));
  }
  const std::shared_ptr<AxisPowers> steep = cache.get(g, 0.1, true, xf);
  CHECK(!steep->kernel);
  CHECK(steep->step == Propagator::row_step(g, xf, 0.1));
  CHECK(steep->bins.size() >= 6);  // extended to step 39 by the larger subset
  // Within a budget, checked before each new entry: one smaller than an entry with its powers
  // drops it when the next is made.
  const FieldParams xg{0.1, Vec2(1.2, -0.3)};
  AxisPowersCache tight(steep->bytes() - 1);
  tight.get(g, 0.1, true, xf)->bins = steep->bins;
  tight.get(g, 0.1, true, xg);
  tight.get(g, 0.1, true, xf);
  CHECK(tight.misses() == 3);
  CHECK(tight.hits() == 0);
}

TEST_CASE("the prior fit climbs the likelihood and keeps to its bounds", "[recon][smoother]") {
  // Measurements of a smooth field (length ~4 cells, amplitude ~2) at one step: the fit must end
  // above where it started and inside the bounds, also when a bound pins it.
  const Lattice l = lattice(20, 2, 3, [](int i, int c) { return 2.0 * std::sin(i / 4.0) * std::cos(c / 4.0); });
  SmootherParams sp;
  const SmootherPrior start{30.0, 50.0, 0.5};
  const PriorSearch fit = fit_prior(l.s, l.Ur, l.Wc, 0.1, sp, start, true);
  CHECK(fit.evaluations > 5);
  CHECK(fit.lml > l.lml(start, 0.01, sp.nugget) + 0.1);
  CHECK(fit.lml == Approx(l.lml(fit.prior, 0.01, sp.nugget)).epsilon(1e-12));
  CHECK(fit.prior.length < 15.0);
  sp.length_max = 25.0;
  sp.length_min = 20.0;
  const PriorSearch pinned = fit_prior(l.s, l.Ur, l.Wc, 0.1, sp, start, true);
  CHECK(pinned.prior.length >= 20.0 - 1e-9);
  CHECK(pinned.prior.length <= 25.0 + 1e-9);
}

TEST_CASE("the anisotropic prior fit finds the rows' and the columns' lengths apart", "[recon][smoother]") {
  // A field that varies over ~2 cells down the rows and ~8 across the columns, measured at one
  // step on a 30 x 30 lattice: fitted apart, the columns' length comes out well above the rows',
  // the fit is at least as likely as the isotropic one from the same start, and its likelihood
  // is the direct one under the two kernels. Fitted isotropic, length_col stays 0 (= length).
  const Lattice l = lattice(30, 2, 2, [](int i, int c) { return 3.0 * std::sin(i / 2.0) * std::cos(c / 8.0); });
  SmootherParams sp;
  sp.fit_memory = false;
  const SmootherPrior start{5.0, 3.0, 0.1};
  sp.fit_anisotropic = false;
  const PriorSearch iso = fit_prior(l.s, l.Ur, l.Wc, 0.1, sp, start, true);
  CHECK(iso.prior.length_col == 0.0);
  CHECK(iso.prior.col_length() == iso.prior.length);
  sp.fit_anisotropic = true;
  const PriorSearch an = fit_prior(l.s, l.Ur, l.Wc, 0.1, sp, start, true);
  INFO("isotropic l " << iso.prior.length << " (lml " << iso.lml << "); anisotropic l_r " << an.prior.length << ", l_c "
                      << an.prior.length_col << " (lml " << an.lml << ")");
  CHECK(an.prior.length_col > 2.5 * an.prior.length);
  CHECK(an.prior.length < iso.prior.length);
  CHECK(an.prior.length_col > iso.prior.length);
  CHECK(an.lml > iso.lml + 0.05);
  CHECK(an.lml == Approx(l.lml(an.prior, 0.01, sp.nugget)).epsilon(1e-12));
}
