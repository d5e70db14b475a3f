#include "recon/axis_kernel.hpp"

#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

bool AxisKernel::applies(double lower, double upper) {
  return std::isfinite(lower) && std::isfinite(upper) && lower > 0.0 && upper > 0.0;
}

AxisKernel::AxisKernel(int n, double lower, double upper) : n_(n), l_(lower), u_(upper) {
  if (n < 1 || !applies(lower, upper))
    throw ParameterError("axis kernel: needs n >= 1 and positive off-diagonals (l = " + fmt_num(lower) +
                         ", u = " + fmt_num(upper) + ")");
  rho_small_ = upper <= lower;
  const double beta = rho_small_ ? std::sqrt(upper / lower) : std::sqrt(lower / upper);
  // Enough for the nearest images on both sides (|r| <= 1); farther ones use std::pow.
  pow_.resize(static_cast<size_t>(4 * (n + 1) + 2 * n + 2));
  pow_[0] = 1.0;
  for (size_t e = 1; e < pow_.size(); ++e) pow_[e] = pow_[e - 1] * beta;
}

double AxisKernel::beta_pow(long e) const {
  if (e < static_cast<long>(pow_.size())) return pow_[static_cast<size_t>(e)];
  return std::pow(pow_[1], static_cast<double>(e));
}

Skellam AxisKernel::skellam(int k) const {
  Skellam h;
  h.k = k;
  if (k <= 0) {
    h.lo = 0;
    h.p = {1.0};
    return h;
  }
  const double ml = k * l_, mu = k * u_;
  const double mean = ml - mu, sd = std::sqrt(ml + mu), x = 2.0 * k * std::sqrt(l_ * u_);
  // The walk below stops at 1e-19 of the peak, within 10 sd (and a margin for Poisson tails).
  const double half = 10.0 * sd + 12.0;
  const int lo = static_cast<int>(std::floor(mean - half)), hi = static_cast<int>(std::ceil(mean + half));
  // The ratios I_q(x) / I_{q-1}(x), q = 1..P, by their continued fraction run backwards from far
  // enough out that its start is forgotten (each step damps it by the ratio squared).
  const int P = std::max(std::abs(lo), std::abs(hi)) + 1;
  const int P0 = static_cast<int>(std::ceil(std::sqrt(double(P) * P + 40.0 * x))) + 20;
  std::vector<double> ratio(static_cast<size_t>(P) + 1, 0.0);
  const double two_over_x = 2.0 / x;
  double r = 0.0;
  for (int q = P0; q > P; --q) r = 1.0 / (q * two_over_x + r);
  for (int q = P; q >= 1; --q) ratio[static_cast<size_t>(q)] = r = 1.0 / (q * two_over_x + r);
  // R(q) = h(q) / h(q - 1): I_q / (rho I_{q-1}) for q >= 1, rho I_{-q} / I_{1-q} inverted for
  // q <= 0 (h(-q) = rho^(2q) h(q)).
  const double rho = std::sqrt(u_ / l_), inv_rho = 1.0 / rho;
  auto R = [&](int q) {
    return q >= 1 ? ratio[static_cast<size_t>(q)] * inv_rho : 1.0 / (rho * ratio[static_cast<size_t>(1 - q)]);
  };
  // The mode, the last q with R(q) >= 1: the distribution is log-concave, so R falls through 1
  // once, near the mean.
  int mode = std::clamp(static_cast<int>(std::lround(mean)), lo, hi);
  while (mode < hi && R(mode + 1) >= 1.0) ++mode;
  while (mode > lo && R(mode) < 1.0) --mode;
  h.lo = lo;
  h.p.assign(static_cast<size_t>(hi - lo + 1), 0.0);
  constexpr double kTiny = 1e-19;  // of the peak: below the floor that drops them
  double v = 1.0, sum = 1.0;
  h.p[static_cast<size_t>(mode - lo)] = 1.0;
  for (int q = mode + 1; q <= hi && v > kTiny; ++q) {
    v *= R(q);
    h.p[static_cast<size_t>(q - lo)] = v;
    sum += v;
  }
  v = 1.0;
  for (int q = mode - 1; q >= lo && v > kTiny; --q) {
    // h(q) = h(q + 1) / R(q + 1).
    v *= q + 1 >= 1 ? rho / ratio[static_cast<size_t>(q + 1)] : rho * ratio[static_cast<size_t>(-q)];
    h.p[static_cast<size_t>(q - lo)] = v;
    sum += v;
  }
  for (double& p : h.p) p /= sum;
  // Drop the tails below 1e-18 of the peak: the dense powers' own error is some 1e-16 of it.
  const double floor = 1e-18 / sum;
  size_t first = 0, last = h.p.size();
  while (first < last && h.p[first] < floor) ++first;
  while (last > first && h.p[last - 1] < floor) --last;
  h.p = std::vector<double>(h.p.begin() + static_cast<long>(first), h.p.begin() + static_cast<long>(last));
  h.lo = lo + static_cast<int>(first);
  return h;
}

void AxisKernel::add_row(const Skellam& h, int i, double w, double* out) const {
  const int n = n_, N = n + 1;
  const int lo = h.lo, hi = h.lo + static_cast<int>(h.p.size()) - 1;
  const double* p = h.p.data();
  const int R = (std::max(std::abs(lo), std::abs(hi)) + 2 * n) / (2 * N) + 1;
  // Each term is beta^e h(q) with e >= 0 (the header), over the j (1..n) whose q is in h's
  // support: the direct term and its images through the ring at 0 and n + 1.
  const int sg = rho_small_ ? 1 : -1;  // rho = beta^sg
  for (int r = -R; r <= R; ++r) {
    const int s = 2 * r * N;
    const long as = std::abs(s);
    if (rho_small_ ? r >= 0 : r <= 0) {
      // rho^(2rN) h(i - j + s): q falls as j rises.
      const double c = w * beta_pow(as);
      const int j0 = std::max(1, i + s - hi), j1 = std::min(n, i + s - lo);
      for (int j = j0; j <= j1; ++j) out[j - 1] += c * p[i - j + s - lo];
    } else {
      // rho^(2rN - 2q) h(-q), q = i - j + s: beta^(as - sg 2 (i - j)) h(j - i - s).
      const int j0 = std::max(1, i + s + lo), j1 = std::min(n, i + s + hi);
      for (int j = j0; j <= j1; ++j) out[j - 1] += w * beta_pow(as - sg * 2L * (i - j)) * p[j - i - s - lo];
    }
    if (rho_small_ ? r >= 0 : r < 0) {
      // rho^(2j + 2rN) h(i + j + s) = beta^(as + sg 2 j) h(i + j + s).
      const int j0 = std::max(1, lo - i - s), j1 = std::min(n, hi - i - s);
      for (int j = j0; j <= j1; ++j) out[j - 1] -= w * beta_pow(as + sg * 2L * j) * p[i + j + s - lo];
    } else {
      // rho^(-2i - 2rN) h(-(i + j + s)) = beta^(as - sg 2 i) h(-(i + j + s)).
      const double c = w * beta_pow(as - sg * 2L * i);
      const int j0 = std::max(1, -hi - i - s), j1 = std::min(n, -lo - i - s);
      for (int j = j0; j <= j1; ++j) out[j - 1] -= c * p[-(i + j + s) - lo];
    }
  }
}

Eigen::MatrixXd AxisKernel::power(int k) const {
  const Skellam h = skellam(k);
  Eigen::MatrixXd At = Eigen::MatrixXd::Zero(n_, n_);  // column i: row i of A^k
  for (int i = 1; i <= n_; ++i) add_row(h, i, 1.0, At.col(i - 1).data());
  return At.transpose();
}

void AxisKernel::fill(const std::vector<FactorKey>& keys, Eigen::Ref<Eigen::MatrixXd> out) const {
  std::vector<size_t> order(keys.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return keys[a].k < keys[b].k; });
  Skellam h;
  bool have = false;
  for (size_t c : order) {
    const FactorKey& q = keys[c];
    if (!have || h.k != q.k) {
      h = skellam(q.k);
      have = true;
    }
    auto col = out.col(static_cast<Eigen::Index>(c));
    col.setZero();
    const CellWeights cw = cell_weights(q.pos, n_);
    for (int t = 0; t < cw.count; ++t) add_row(h, cw.cell[t], cw.weight[t], col.data());
  }
}

}  // namespace adfield
