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

// The subset's U^T K U for the columns idx of V, under the kernel K = F F^T (kernel_factor).
void products(const Mat& V, const std::vector<int>& idx, const Mat& F, Mat& P) {
  Mat Vs(V.rows(), static_cast<Eigen::Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) Vs.col(static_cast<Eigen::Index>(i)) = V.col(idx[i]);
  Mat FV;
  factor_gram(F, Vs, FV, P);
}
// The searched coordinates x = (log l, log a, log tau, log lambda, log l_c): which are searched
// (log l, log a, then log tau and log lambda when they are fitted, and log l_c when the columns'
// length is fitted apart), their bounds, and the prior a point stands for.
struct PriorCoordinates {
  const SmootherParams& p;
  const SmootherPrior& current;
  std::vector<size_t> dims{0, 1};
  std::array<double, 5> lo, hi;

  PriorCoordinates(const SmootherParams& params, const SmootherPrior& cur)
      : p(params),
        current(cur),
        lo{std::log(p.length_min), std::log(p.amplitude_min), std::log(p.model_sd_min), std::log(p.memory_min),
           std::log(p.length_min)},
        hi{std::log(p.length_max), std::log(p.amplitude_max), std::log(p.model_sd_max), std::log(p.memory_max),
           std::log(p.length_max)} {
    if (p.fit_model_error) dims.push_back(2);
    if (p.fit_memory) dims.push_back(3);
    if (p.fit_anisotropic) dims.push_back(4);
  }
  // lambda at its upper bound is "never forgets" (0).
  double memory_of(const std::array<double, 5>& x) const {
    if (!p.fit_memory) return current.memory;
    return x[3] >= hi[3] ? 0.0 : std::exp(x[3]);
  }
  double tau_of(const std::array<double, 5>& x) const { return p.fit_model_error ? std::exp(x[2]) : current.model_sd; }
  double col_length_of(const std::array<double, 5>& x) const { return std::exp(p.fit_anisotropic ? x[4] : x[0]); }
  // The start: the current prior (tau from the noise when it has none, lambda "never" when 0),
  // within the bounds.
  std::array<double, 5> start(double sigma) const {
    const double tau0 = current.model_sd > 0 ? current.model_sd : std::max(p.model_sd_min, 0.1 * std::max(sigma, 0.01));
    const double lambda0 = current.memory > 0 ? std::log(current.memory) : hi[3];
    std::array<double, 5> x{std::log(current.length), std::log(current.amplitude), std::log(tau0), lambda0,
                            std::log(current.col_length())};
    for (size_t d = 0; d < 5; ++d) x[d] = std::clamp(x[d], lo[d], hi[d]);
    return x;
  }
  SmootherPrior prior(const std::array<double, 5>& x) const {
    return SmootherPrior{std::exp(x[0]), std::exp(x[1]), tau_of(x), memory_of(x),
                         p.fit_anisotropic ? std::exp(x[4]) : current.length_col};
  }
};

// The subset's log likelihood at a point, counted, with the axes' products cached per length (the
// rows' and the columns' apart) and the points already evaluated looked up: the search comes back
// to its previous point, bit for bit, about one probe in seven.
class PriorLikelihood {
 public:
  PriorLikelihood(const FitSubset& s, const Mat& U, const Mat& W, double sigma, const PriorCoordinates& c)
      : s_(s), U_(U), W_(W), sigma_(sigma), c_(c) {}
  double operator()(const std::array<double, 5>& x) {
    for (const auto& [sx, sv] : seen_)
      if (sx == x) return sv;
    const double len = std::exp(x[0]), len_c = c_.col_length_of(x), amp = std::exp(x[1]), tau = c_.tau_of(x);
    ++evaluations;
    Mat& pr = cached(cache_r_, len);
    if (pr.size() == 0) products(U_, s_.rf, factor(static_cast<int>(U_.rows()), len), pr);
    Mat& pc = cached(cache_c_, len_c);
    if (pc.size() == 0) products(W_, s_.cf, factor(static_cast<int>(W_.rows()), len_c), pc);
    const double a2 = amp * amp, nv = sigma_ * sigma_ + tau * tau + c_.p.nugget * a2;
    const double value = subset_likelihood(s_, pr, pc, a2, nv, c_.memory_of(x), nullptr);
    seen_.emplace_back(x, value);
    return value;
  }
  // Keep the caches small: entries for lengths no longer near the point are dropped.
  void trim() {
    for (auto* cache : {&cache_r_, &cache_c_})
      if (cache->size() > 6) cache->erase(cache->begin(), cache->begin() + static_cast<long>(cache->size() - 6));
  }
  int evaluations = 0;

 private:
  struct Cached {
    double length;
    Mat p;
  };
  // The kernel's factor on n cells at length len: an isotropic prior on a square grid asks for the
  // same one for the rows and the columns (the last two kept).
  struct Factor {
    int n;
    double length;
    Mat F;
  };
  const Mat& factor(int n, double len) {
    for (const Factor& f : factors_)
      if (f.n == n && f.length == len) return f.F;
    if (factors_.size() >= 2) factors_.erase(factors_.begin());
    factors_.push_back(Factor{n, len, kernel_factor(se_kernel(n, len))});
    return factors_.back().F;
  }
  static Mat& cached(std::vector<Cached>& cache, double len) {
    for (auto& e : cache)
      if (e.length == len) return e.p;
    cache.push_back(Cached{len, Mat()});
    return cache.back().p;
  }
  const FitSubset& s_;
  const Mat &U_, &W_;
  double sigma_;
  const PriorCoordinates& c_;
  std::vector<Cached> cache_r_, cache_c_;
  std::vector<Factor> factors_;
  std::vector<std::pair<std::array<double, 5>, double>> seen_;
};
}  // namespace

PriorSearch fit_prior(const FitSubset& s, const Mat& U, const Mat& W, double sigma, const SmootherParams& p,
                      const SmootherPrior& current, bool first) {
  const PriorCoordinates coords(p, current);
  PriorLikelihood eval(s, U, W, sigma, coords);
  // Coordinate steps from x, each searched coordinate up and down: the best probe is taken, or
  // every step is halved when none rises; 30 rounds at most, until l's step is below 4 %.
  std::array<double, 5> x = coords.start(sigma);
  double best = eval(x);
  std::array<double, 5> step{std::log(first ? 1.5 : 1.2), std::log(first ? 2.0 : 1.3), std::log(first ? 3.0 : 1.5),
                             std::log(first ? 3.0 : 1.5), 0.0};
  step[4] = step[0];  // the columns' length steps as the rows' does
  for (int iter = 0; iter < 30 && step[0] > std::log(1.04); ++iter) {
    std::array<double, 5> bx = x;
    double bv = best;
    for (size_t u : coords.dims)
      for (double sign : {1.0, -1.0}) {
        std::array<double, 5> c = x;
        c[u] = std::clamp(x[u] + sign * step[u], coords.lo[u], coords.hi[u]);
        if (c[u] == x[u]) continue;
        const double v = eval(c);
        if (v > bv + 1e-9) bv = v, bx = c;
      }
    if (bv > best) {
      x = bx, best = bv;
    } else {
      for (double& st : step) st *= 0.5;
    }
    eval.trim();
  }
  PriorSearch out;
  out.prior = coords.prior(x);
  out.lml = best / static_cast<double>(s.size());
  out.evaluations = eval.evaluations;
  return out;
}

}  // namespace adfield
