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
  Mat KV;
  gram(se_kernel(n, len), Vs, KV, P);
}
}  // namespace

PriorSearch fit_prior(const FitSubset& s, const Mat& U, const Mat& W, double sigma, const SmootherParams& p,
                      const SmootherPrior& current, bool first) {
  PriorSearch out;
  const int nr = static_cast<int>(U.rows()), nc = static_cast<int>(W.rows());
  // Products cached per length.
  struct Cached {
    double length;
    Mat r, c;
  };
  std::vector<Cached> cache;
  // The searched coordinates: log l, log a, then log tau and log lambda when they are fitted.
  std::vector<size_t> dims{0, 1};
  if (p.fit_model_error) dims.push_back(2);
  if (p.fit_memory) dims.push_back(3);
  const std::array<double, 4> lo{std::log(p.length_min), std::log(p.amplitude_min), std::log(p.model_sd_min),
                                 std::log(p.memory_min)};
  const std::array<double, 4> hi{std::log(p.length_max), std::log(p.amplitude_max), std::log(p.model_sd_max),
                                 std::log(p.memory_max)};
  // lambda at its upper bound is "never forgets" (0).
  auto memory_of = [&](const std::array<double, 4>& x) {
    if (!p.fit_memory) return current.memory;
    return x[3] >= hi[3] ? 0.0 : std::exp(x[3]);
  };
  auto tau_of = [&](const std::array<double, 4>& x) { return p.fit_model_error ? std::exp(x[2]) : current.model_sd; };
  // Points already evaluated (the search comes back to its previous point, bit for bit, about one
  // probe in seven): their value is looked up, not computed again.
  std::vector<std::pair<std::array<double, 4>, double>> seen;
  auto eval = [&](const std::array<double, 4>& x) {
    for (const auto& [sx, sv] : seen)
      if (sx == x) return sv;
    const double len = std::exp(x[0]), amp = std::exp(x[1]), tau = tau_of(x);
    Cached* c = nullptr;
    for (auto& e : cache)
      if (e.length == len) c = &e;
    if (!c) {
      cache.push_back(Cached{len, Mat(), Mat()});
      c = &cache.back();
    }
    ++out.evaluations;
    if (c->r.size() == 0) products(U, s.rf, nr, len, c->r);
    if (c->c.size() == 0) products(W, s.cf, nc, len, c->c);
    const double a2 = amp * amp, nv = sigma * sigma + tau * tau + p.nugget * a2;
    const double value = subset_likelihood(s, c->r, c->c, a2, nv, memory_of(x), nullptr);
    seen.emplace_back(x, value);
    return value;
  };
  const double tau0 = current.model_sd > 0 ? current.model_sd : std::max(p.model_sd_min, 0.1 * std::max(sigma, 0.01));
  const double lambda0 = current.memory > 0 ? std::log(current.memory) : hi[3];
  std::array<double, 4> x{std::log(current.length), std::log(current.amplitude), std::log(tau0), lambda0};
  for (size_t d = 0; d < 4; ++d) x[d] = std::clamp(x[d], lo[d], hi[d]);
  double best = eval(x);
  std::array<double, 4> step{std::log(first ? 1.5 : 1.2), std::log(first ? 2.0 : 1.3), std::log(first ? 3.0 : 1.5),
                             std::log(first ? 3.0 : 1.5)};
  for (int iter = 0; iter < 30 && step[0] > std::log(1.04); ++iter) {
    std::array<double, 4> bx = x;
    double bv = best;
    for (size_t u : dims)
      for (double sign : {1.0, -1.0}) {
        std::array<double, 4> c = x;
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
    // Keep the cache small: entries for lengths no longer near the point are dropped.
    if (cache.size() > 6) cache.erase(cache.begin(), cache.begin() + static_cast<long>(cache.size() - 6));
  }
  out.prior = SmootherPrior{std::exp(x[0]), std::exp(x[1]), tau_of(x), memory_of(x)};
  out.lml = best / static_cast<double>(s.size());
  return out;
}

}  // namespace adfield
