// bench/smoother's section 0: the units the marginal estimator and the parameter uncertainty
// repeat, each beside its baseline.
#include "units.hpp"

#include <algorithm>
#include <cstdio>
#include <vector>

#include <Eigen/Core>

#include "../common/median.hpp"
#include "common/clock.hpp"
#include "field/initial.hpp"
#include "recon/axis_powers.hpp"
#include "recon/factor_vectors.hpp"
#include "recon/kernel.hpp"
#include "recon/propagator.hpp"
#include "recon/smoother.hpp"
#include "track.hpp"

namespace adfield::bench {

// One log likelihood of the fit subset (300 measurements of a 300-step sweep on 100 x 100), ms.
double subset_eval_ms() {
  const Grid g{100, 100, 0.8};
  const double ts = 0.1;
  std::vector<double> eval_t;
  const FieldParams truth{1.0, Vec2(0.6, -0.8)};
  const Frame z0 = gaussian_blobs(g, {{17, 41, 20.9, 10, 14}, {72, 69, 20.9, 10, 14}});
  SmootherParams sp;
  sp.fit = false;
  Smoother sm(g, ts, 0.1, sp);
  sm.set_field_params(truth);
  feed(sm, g, 300, z0, truth, ts);
  for (int rep = 0; rep < 7; ++rep) {
    const auto t0 = Clock::now();
    // A fit capped at 4 evaluations: the simplex's first points, each one subset likelihood.
    const Smoother::ParamFit f = sm.fit_field_params(FieldParams{1.0 + 0.01 * rep, truth.v}, 10.0, 10.0, 4);
    eval_t.push_back(since(t0) / std::max(f.evaluations, 1));
  }
  return 1e3 * median(eval_t);
}

namespace {
// One axis's Gram matrix V^T K V of 300 factor vectors on 98 interior cells, the fit subset's at
// each new theta, v: gram (K V, then V^T (K V)), the baseline, beside factor_gram (F^T V, then
// its syrk, under the kernel's pivoted-Cholesky factor; the subsets' and the prior fit's), at
// the prior's lengths of 3, 6 and 12 cells.
void time_gram() {
  const int n = 98, c = 300;
  const Eigen::MatrixXd V = Eigen::MatrixXd::Random(n, c);
  for (double len : {3.0, 6.0, 12.0}) {
    const Eigen::MatrixXd K = se_kernel(n, len);
    std::vector<double> full_t, factor_t;
    Eigen::MatrixXd KV, P, FV, Pf, F;
    for (int rep = 0; rep < 41; ++rep) {
      auto t0 = Clock::now();
      gram(K, V, KV, P);
      full_t.push_back(since(t0));
      t0 = Clock::now();
      F = kernel_factor(K);
      factor_gram(F, V, FV, Pf);
      factor_t.push_back(since(t0));
    }
    std::printf(
        "  Gram matrix of %d factor vectors at length %.0f: gram %.3f ms, factor_gram %.3f ms with its factor "
        "(rank %d; ratio %.2f; largest difference %.1e of the largest entry)\n",
        c, len, 1e3 * median(full_t), 1e3 * median(factor_t), static_cast<int>(F.cols()),
        median(full_t) / median(factor_t), (P - Pf).cwiseAbs().maxCoeff() / P.cwiseAbs().maxCoeff());
  }
}

// The factor vectors of a fit subset at a new theta, v (300 measurements: four robots at every
// fourth step to 300, rows of 11 cells apart, along the 98 interior rows): the one-step
// propagator and its binary powers (fill_factors, the baseline) beside the closed form
// (axis_kernel.hpp), each from nothing, as a search's new point makes them.
void time_factors() {
  const Grid g{100, 100, 0.8};
  const double ts = 0.1;
  const int n = g.rows - 2;
  std::vector<FactorKey> keys;
  for (int k = 1; k <= 300; k += 4)
    for (int r : {6, 16, 50, 60}) keys.push_back(FactorKey{k, r + 0.25 * (k % 3)});
  std::vector<double> bin_t, closed_t;
  double diff = 0;
  Eigen::MatrixXd a(n, static_cast<Eigen::Index>(keys.size())), b(n, static_cast<Eigen::Index>(keys.size()));
  for (int rep = 0; rep < 21; ++rep) {
    const FieldParams p{1.0 + 0.01 * rep, Vec2(0.6, -0.8)};
    auto t0 = Clock::now();
    std::vector<Eigen::MatrixXd> bins;
    fill_factors(bins, Propagator::row_step(g, p, ts), keys, n, a);
    bin_t.push_back(since(t0));
    t0 = Clock::now();
    AxisPowers::make(g, ts, true, p).fill(keys, n, b);
    closed_t.push_back(since(t0));
    diff = std::max(diff, (a - b).cwiseAbs().maxCoeff());
  }
  std::printf(
      "  factor vectors of %zu measurements at a new theta, v (one axis): binary powers %.3f ms, closed form "
      "%.3f ms (ratio %.1f; largest difference %.1e)\n",
      keys.size(), 1e3 * median(bin_t), 1e3 * median(closed_t), median(bin_t) / median(closed_t), diff);
}

}  // namespace

// The units the marginal estimator and the parameter uncertainty repeat: one propagator for a new
// theta, v (the two 1-D exponentials: the dense Pade-13 expm, the baseline, beside the tridiagonal
// Taylor one the propagator uses), one log likelihood of the fit subset (300 measurements of a
// 300-step sweep on 100 x 100), then the factor vectors (time_factors) and the Gram matrices
// (time_gram), each beside its baseline.
void time_units() {
  const Grid g{100, 100, 0.8};
  const double ts = 0.1;
  std::vector<double> dense_t, tri_t;
  double diff = 0;
  for (int rep = 0; rep < 21; ++rep) {
    const FieldParams p{1.0 + 0.01 * rep, Vec2(0.6, -0.8)};
    auto t0 = Clock::now();
    const Eigen::MatrixXd ar = expm(ts * Propagator::row_operator(g, p)),
                          ac = expm(ts * Propagator::col_operator(g, p));
    dense_t.push_back(since(t0));
    t0 = Clock::now();
    const Propagator prop(g, p, ts);
    tri_t.push_back(since(t0));
    diff = std::max({diff, (ar - prop.row_step()).cwiseAbs().maxCoeff(), (ac - prop.col_step()).cwiseAbs().maxCoeff()});
  }
  std::printf("0. units (medians)\n");
  std::printf(
      "  propagator for a new theta, v: dense Pade expm %.2f ms, tridiagonal Taylor %.2f ms (ratio %.1f; "
      "largest difference %.1e)\n",
      1e3 * median(dense_t), 1e3 * median(tri_t), median(dense_t) / median(tri_t), diff);
  std::printf("  one log likelihood of the fit subset (300 measurements): %.2f ms\n", subset_eval_ms());
  time_factors();
  time_gram();
}

}  // namespace adfield::bench
