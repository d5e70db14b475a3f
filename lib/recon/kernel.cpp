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

Eigen::MatrixXd kernel_factor(const Eigen::MatrixXd& K, double rel_trace) {
  // Pivoted Cholesky: each column is the largest remaining diagonal's, until what is left of the
  // trace (the remainder K - F F^T is positive semi-definite) is within rel_trace of K's.
  const Eigen::Index n = K.rows();
  Eigen::VectorXd d = K.diagonal();
  const double stop = rel_trace * d.sum();
  Eigen::MatrixXd F(n, n);
  Eigen::Index r = 0;
  while (r < n && d.sum() > stop) {
    Eigen::Index p = 0;
    const double dp = d.maxCoeff(&p);
    if (!(dp > 0)) break;
    F.col(r) = K.col(p) - F.leftCols(r) * F.row(p).head(r).transpose();
    F.col(r) /= std::sqrt(dp);
    d -= F.col(r).cwiseAbs2();
    d(p) = 0;
    d = d.cwiseMax(0.0);
    ++r;
  }
  return F.leftCols(r);
}

void factor_gram(const Eigen::MatrixXd& F, const Eigen::MatrixXd& V, Eigen::MatrixXd& W, Eigen::MatrixXd& P) {
  W.resize(F.cols(), V.cols());
  P.resize(V.cols(), V.cols());
  dense::gemm(true, false, 1.0, F, V, 0.0, W);
  dense::gram_tn(W, P);
}

void gram(const Eigen::MatrixXd& K, const Eigen::MatrixXd& V, Eigen::MatrixXd& KV, Eigen::MatrixXd& P) {
  KV.resize(K.rows(), V.cols());
  P.resize(V.cols(), V.cols());
  dense::gemm(false, false, 1.0, K, V, 0.0, KV);
  dense::gemm(true, false, 1.0, V, KV, 0.0, P);
}

}  // namespace adfield
