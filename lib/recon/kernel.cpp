#include "recon/kernel.hpp"

#include <algorithm>
#include <cmath>

#include "recon/dense.hpp"

namespace adfield {

Eigen::MatrixXd se_kernel(int n, double length) {
  Eigen::MatrixXd K(n, n);
  const double s = 1.0 / (2.0 * length * length);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) K(i, j) = std::exp(-s * double(i - j) * double(i - j));
  return K;
}

std::vector<double> memory_decay(double lambda, int max_lag) {
  std::vector<double> d(static_cast<size_t>(std::max(max_lag, 0) + 1), 1.0);
  if (lambda > 0)
    for (size_t lag = 1; lag < d.size(); ++lag) d[lag] = std::exp(-static_cast<double>(lag) / lambda);
  return d;
}

void gram(const Eigen::MatrixXd& K, const Eigen::MatrixXd& V, Eigen::MatrixXd& KV, Eigen::MatrixXd& P) {
  KV.resize(K.rows(), V.cols());
  P.resize(V.cols(), V.cols());
  dense::gemm(false, false, 1.0, K, V, 0.0, KV);
  dense::gemm(true, false, 1.0, V, KV, 0.0, P);
}

}  // namespace adfield
