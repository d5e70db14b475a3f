#include "recon/factor_vectors.hpp"

#include <algorithm>
#include <cmath>

#include "recon/dense.hpp"

namespace adfield {

namespace {
// bins[j] = A^(2^j) for j <= top, squaring the last as matrix_power does.
void extend_bins(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, int top) {
  if (bins.empty()) bins.push_back(step);
  while (static_cast<int>(bins.size()) <= top) {
    const Eigen::Index n = step.rows();
    Eigen::MatrixXd sq(n, n);
    dense::gemm(false, false, 1.0, bins.back(), bins.back(), 0.0, sq);
    bins.push_back(std::move(sq));
  }
}
}  // namespace

CellWeights cell_weights(double pos, int n) {
  CellWeights cw;
  const int i0 = static_cast<int>(std::floor(pos));
  const double w = pos - i0;
  for (int t = 0; t < 2; ++t) {
    const int cell = i0 + t;
    const double wt = t == 0 ? 1.0 - w : w;
    if (wt != 0.0 && cell >= 1 && cell <= n) {
      cw.cell[cw.count] = cell;
      cw.weight[cw.count] = wt;
      ++cw.count;
    }
  }
  return cw;
}

Eigen::MatrixXd power_from_bins(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, int k) {
  const Eigen::Index n = step.rows();
  if (k <= 0) return Eigen::MatrixXd::Identity(n, n);
  int top = 0;
  while ((k >> (top + 1)) > 0) ++top;
  extend_bins(bins, step, top);
  Eigen::MatrixXd result, tmp(n, n);
  bool identity = true;
  for (int j = 0; j <= top; ++j) {
    if (!((k >> j) & 1)) continue;
    if (identity) {
      result = bins[static_cast<size_t>(j)];
      identity = false;
    } else {
      dense::gemm(false, false, 1.0, result, bins[static_cast<size_t>(j)], 0.0, tmp);
      result.swap(tmp);
    }
  }
  return result;
}

void fill_factors(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, const std::vector<FactorKey>& keys,
                  int n, Eigen::Ref<Eigen::MatrixXd> out) {
  const int f = static_cast<int>(keys.size());
  int kmax = 0;
  for (int i = 0; i < f; ++i) {
    const FactorKey& q = keys[static_cast<size_t>(i)];
    auto col = out.col(i);
    col.setZero();
    const CellWeights cw = cell_weights(q.pos, n);
    for (int t = 0; t < cw.count; ++t) col(cw.cell[t] - 1) += cw.weight[t];
    kmax = std::max(kmax, q.k);
  }
  if (bins.empty()) bins.push_back(step);
  std::vector<int> idx;
  Eigen::MatrixXd in, res;
  for (int j = 0; (kmax >> j) > 0; ++j) {
    extend_bins(bins, step, j);
    idx.clear();
    for (int i = 0; i < f; ++i)
      if ((keys[static_cast<size_t>(i)].k >> j) & 1) idx.push_back(i);
    if (idx.empty()) continue;
    const int c = static_cast<int>(idx.size());
    in.resize(n, c);
    res.resize(n, c);
    for (int t = 0; t < c; ++t) in.col(t) = out.col(idx[static_cast<size_t>(t)]);
    dense::gemm(true, false, 1.0, bins[static_cast<size_t>(j)], in, 0.0, res);
    for (int t = 0; t < c; ++t) out.col(idx[static_cast<size_t>(t)]) = res.col(t);
  }
}

}  // namespace adfield
