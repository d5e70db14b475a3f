#include "recon/prior_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "recon/kernel.hpp"

namespace adfield {

namespace {
using Mat = Eigen::MatrixXd;

// The subset's U^T K U for the columns idx of V, under the kernel of length len.
void products(const Mat& V, const std::vector<int>& idx, int n, double len, Mat& P) {
  Mat Vs(n, static_cast<Eigen::Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) Vs.col(static_cast<Eigen::Index>(i)) = V.col(idx[i]);
  Mat FV;
  factor_gram(kernel_factor(se_kernel(n, len)), Vs, FV, P);
}
}  // namespace

PriorSearch fit_prior(const FitSubset& s, const Mat& U, const Mat& W, double sigma, const SmootherParams& p,
                      const SmootherPrior& current, bool first) {
  PriorSearch out;
  const int nr = static_cast<int>(U.rows()), nc = static_cast<int>(W.rows());
  // Products cached per length, the rows' and the columns' apart.
  struct Cached {
    double length;
    Mat p;
  };
  std::vector<Cached> cache_r, cache_c;
  auto cached = [](std::vector<Cached>& cache, double len) -> Mat& {
    for (auto& e : cache)
      if (e.length == len) return e.p;
    cache.push_back(Cached{len, Mat()});
    return cache.back().p;
  };
  // The searched coordinates: log l, log a, then log tau and log lambda when they are fitted, and
  // log l_c when the columns' length is fitted apart.
  std::vector<size_t> dims{0, 1};
  if (p.fit_model_error) dims.push_back(2);
  if (p.fit_memory) dims.push_back(3);
  if (p.fit_anisotropic) dims.push_back(4);
  const std::array<double, 5> lo{std::log(p.length_min), std::log(p.amplitude_min), std::log(p.model_sd_min),
                                 std::log(p.memory_min), std::log(p.length_min)};
  const std::array<double, 5> hi{std::log(p.length_max), std::log(p.amplitude_max), std::log(p.model_sd_max),
                                 std::log(p.memory_max), std::log(p.length_max)};
  // lambda at its upper bound is "never forgets" (0).
  auto memory_of = [&](const std::array<double, 5>& x) {
    if (!p.fit_memory) return current.memory;
    return x[3] >= hi[3] ? 0.0 : std::exp(x[3]);
  };
  auto tau_of = [&](const std::array<double, 5>& x) { return p.fit_model_error ? std::exp(x[2]) : current.model_sd; };
  auto col_length_of = [&](const std::array<double, 5>& x) { return std::exp(p.fit_anisotropic ? x[4] : x[0]); };
  // Points already evaluated (the search comes back to its previous point, bit for bit, about one
  // probe in seven): their value is looked up, not computed again.
  std::vector<std::pair<std::array<double, 5>, double>> seen;
  auto eval = [&](const std::array<double, 5>& x) {
    for (const auto& [sx, sv] : seen)
      if (sx == x) return sv;
    const double len = std::exp(x[0]), len_c = col_length_of(x), amp = std::exp(x[1]), tau = tau_of(x);
    ++out.evaluations;
    Mat& pr = cached(cache_r, len);
    if (pr.size() == 0) products(U, s.rf, nr, len, pr);
    Mat& pc = cached(cache_c, len_c);
    if (pc.size() == 0) products(W, s.cf, nc, len_c, pc);
    const double a2 = amp * amp, nv = sigma * sigma + tau * tau + p.nugget * a2;
    const double value = subset_likelihood(s, pr, pc, a2, nv, memory_of(x), nullptr);
    seen.emplace_back(x, value);
    return value;
  };
  const double tau0 = current.model_sd > 0 ? current.model_sd : std::max(p.model_sd_min, 0.1 * std::max(sigma, 0.01));
  const double lambda0 = current.memory > 0 ? std::log(current.memory) : hi[3];
  std::array<double, 5> x{std::log(current.length), std::log(current.amplitude), std::log(tau0), lambda0,
                          std::log(current.col_length())};
  for (size_t d = 0; d < 5; ++d) x[d] = std::clamp(x[d], lo[d], hi[d]);
  double best = eval(x);
  std::array<double, 5> step{std::log(first ? 1.5 : 1.2), std::log(first ? 2.0 : 1.3), std::log(first ? 3.0 : 1.5),
                             std::log(first ? 3.0 : 1.5), 0.0};
  step[4] = step[0];  // the columns' length steps as the rows' does
  for (int iter = 0; iter < 30 && step[0] > std::log(1.04); ++iter) {
    std::array<double, 5> bx = x;
    double bv = best;
    for (size_t u : dims)
      for (double sign : {1.0, -1.0}) {
        std::array<double, 5> c = x;
        c[u] = std::clamp(x[u] + sign * step[u], lo[u], hi[u]);
        if (c[u] == x[u]) continue;
        const double v = eval(c);
        if (v > bv + 1e-9) bv = v, bx = c;
      }
    if (bv > best) {
      x = bx, best = bv;
    } else {
      for (double& st : step) st *= 0.5;
    }
    // Keep the caches small: entries for lengths no longer near the point are dropped.
    for (auto* cache : {&cache_r, &cache_c})
      if (cache->size() > 6) cache->erase(cache->begin(), cache->begin() + static_cast<long>(cache->size() - 6));
  }
  out.prior = SmootherPrior{std::exp(x[0]), std::exp(x[1]), tau_of(x), memory_of(x),
                            p.fit_anisotropic ? std::exp(x[4]) : current.length_col};
  out.lml = best / static_cast<double>(s.size());
  return out;
}

}  // namespace adfield
