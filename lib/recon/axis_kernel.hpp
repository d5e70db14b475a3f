#pragma once
// Powers of one axis's one-step propagator in closed form. The axis operator (propagator.cpp) is
// the n x n tridiagonal Toeplitz T with l = d + a below the diagonal, -(l + u) on it and
// u = d - a above it (d = ts theta / dx^2, a = ts v / 2dx), z = 0 on the ring (cells 0, n + 1),
// and A = exp(T). When l, u > 0 (the cell Peclet number |v| dx / theta below 2) T is similar to
// a symmetric M: T = S^-1 M S, S = diag(rho^i), rho = sqrt(u / l), M with sqrt(l u) off the
// diagonal, whose exponential on the ring is the infinite lattice's kernel summed over its images
// at 0 and n + 1. Taken back through S (i, j = 1..n, N = n + 1):
//   (A^k)_ij = sum_r [ rho^(2rN) h_k(i - j + 2rN) - rho^(2j + 2rN) h_k(i + j + 2rN) ],
// h_k the Skellam distribution of Pois(k l) - Pois(k u) (a walk that steps right at rate l, left
// at rate u, for k steps of ts). With h_k(-q) = rho^(2q) h_k(q) every term is written as
// beta^e h_k(q), beta = min(rho, 1/rho), e >= 0: no term exceeds h_k's peak, so the entries have
// an absolute error of a few ulps of it, as the dense powers do. A row of A^k costs n times the
// few images within reach, against 2 n^3 a squaring; h_k costs one pass over its support.
// docs/recon.md ("Powers in closed form") compares it with the binary powers.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "recon/factor_vectors.hpp"

namespace adfield {

/// h_k over [lo, lo + p.size()): the distribution of Pois(k l) - Pois(k u), zero outside.
struct Skellam {
  int k = 0;
  int lo = 0;
  std::vector<double> p;
  double at(int q) const {
    const int i = q - lo;
    return i >= 0 && i < static_cast<int>(p.size()) ? p[static_cast<size_t>(i)] : 0.0;
  }
};

class AxisKernel {
 public:
  /// n interior cells, the operator's lower (l) and upper (u) diagonals; applies() must hold.
  AxisKernel(int n, double lower, double upper);
  /// Whether the closed form holds: l > 0 and u > 0 (finite).
  static bool applies(double lower, double upper);

  /// h_k (k >= 0), its tails below 1e-18 of its peak dropped.
  Skellam skellam(int k) const;
  /// out[j - 1] += w (A^k)_ij, j = 1..n, for the interior cell i (1..n) and h = skellam(k).
  void add_row(const Skellam& h, int i, double w, double* out) const;
  /// A^k, n x n.
  Eigen::MatrixXd power(int k) const;
  /// The factor vectors of keys into columns [0, keys.size()) of out (n rows), as fill_factors
  /// (factor_vectors.hpp) makes them: (A^k)^T e, e the cell's unit vector or its two bilinear
  /// weights, the ring contributing nothing. h_k once per distinct step.
  void fill(const std::vector<FactorKey>& keys, Eigen::Ref<Eigen::MatrixXd> out) const;
  std::size_t table_size() const { return pow_.size(); }

 private:
  int n_;
  double l_, u_;
  bool rho_small_;           // rho = sqrt(u / l) <= 1
  std::vector<double> pow_;  // beta^e, e = 0 .. size - 1 (beta = min(rho, 1 / rho))
  double beta_pow(long e) const;
};

}  // namespace adfield
