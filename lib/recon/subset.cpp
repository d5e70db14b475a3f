#include "recon/subset.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "recon/dense.hpp"
#include "recon/kernel.hpp"
#include "recon/propagator.hpp"

namespace adfield {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;
}

int subset_stride(int m, int max_measurements) { return std::max(1, (m + max_measurements - 1) / max_measurements); }

FitSubset make_fit_subset(const std::vector<SmootherMeasurement>& meas, const std::vector<FactorKey>& row_keys,
                          const std::vector<FactorKey>& col_keys, int max_measurements) {
  const int m = static_cast<int>(meas.size());
  std::vector<int> steps;
  for (const SmootherMeasurement& q : meas)
    if (steps.empty() || steps.back() != q.k) steps.push_back(q.k);
  const int q = subset_stride(m, max_measurements);
  FitSubset s;
  size_t si = 0;
  for (int j = 0; j < m; ++j) {
    const SmootherMeasurement& x = meas[static_cast<size_t>(j)];
    while (steps[si] != x.k) ++si;
    if (si % static_cast<size_t>(q) != 0) continue;
    s.subset.push_back(j);
    s.rf.push_back(x.rf);
    s.cf.push_back(x.cf);
    s.y.push_back(x.y);
    s.k.push_back(x.k);
  }
  std::sort(s.rf.begin(), s.rf.end());
  s.rf.erase(std::unique(s.rf.begin(), s.rf.end()), s.rf.end());
  std::sort(s.cf.begin(), s.cf.end());
  s.cf.erase(std::unique(s.cf.begin(), s.cf.end()), s.cf.end());
  for (int j : s.subset) {
    const SmootherMeasurement& x = meas[static_cast<size_t>(j)];
    s.lr.push_back(static_cast<int>(std::lower_bound(s.rf.begin(), s.rf.end(), x.rf) - s.rf.begin()));
    s.lc.push_back(static_cast<int>(std::lower_bound(s.cf.begin(), s.cf.end(), x.cf) - s.cf.begin()));
  }
  for (int f : s.rf) s.rkeys.push_back(row_keys[static_cast<size_t>(f)]);
  for (int f : s.cf) s.ckeys.push_back(col_keys[static_cast<size_t>(f)]);
  return s;
}

double subset_likelihood(const FitSubset& s, const Eigen::MatrixXd& Pr, const Eigen::MatrixXd& Pc, double a2, double nv,
                         double memory, Eigen::MatrixXd* alpha) {
  const int m = s.size();
  const std::vector<double> decay = memory_decay(memory, m > 0 ? s.k.back() - s.k.front() : 0);
  Eigen::MatrixXd S(m, m);
  // Column l of the lower triangle from columns lr[l] of Pr and lc[l] of Pc: the same products in
  // the same order as entry by entry, without making each entry's two addresses anew (a third of
  // the time in a scratch timing; about 1 % of a lawnmower episode, whose loop waits on its loads).
  const int *lr = s.lr.data(), *lc = s.lc.data(), *ks = s.k.data();
  const double* dec = decay.data();
  for (int l = 0; l < m; ++l) {
    const double* pr = Pr.col(lr[l]).data();
    const double* pc = Pc.col(lc[l]).data();
    const int kl = ks[l];  // k_j >= k_l for j >= l
    double* col = S.col(l).data();
    col[l] = a2 * pr[lr[l]] * pc[lc[l]] * dec[0] + nv;
    for (int j = l + 1; j < m; ++j) col[j] = a2 * pr[lr[j]] * pc[lc[j]] * dec[ks[j] - kl] + 0.0;
  }
  if (!dense::potrf_lower(S)) return -std::numeric_limits<double>::infinity();
  Eigen::MatrixXd b(m, 1);
  for (int j = 0; j < m; ++j) b(j, 0) = s.y[static_cast<size_t>(j)];
  dense::trsm_left_lower(S, b, false);
  double logdet = 0;
  for (int j = 0; j < m; ++j) logdet += 2.0 * std::log(S(j, j));
  if (alpha) {
    *alpha = b;
    dense::trsm_left_lower(S, *alpha, true);
  }
  return -0.5 * b.squaredNorm() - 0.5 * logdet - 0.5 * m * kLog2Pi;
}

SubsetProblem::SubsetProblem(const Grid& grid, double ts, const FitSubset& s, const Eigen::MatrixXd& fr,
                             const Eigen::MatrixXd& fc, double a2, double noise_var, double memory,
                             AxisPowersCache* powers)
    : grid_(grid), ts_(ts), s_(s), fr_(fr), fc_(fc), a2_(a2), nv_(noise_var), memory_(memory), powers_(powers) {}

SubsetProblem::Axis SubsetProblem::axis(bool rows, const FieldParams& fp) const {
  Axis a;
  const int n = rows ? grid_.rows - 2 : grid_.cols - 2;
  const std::vector<FactorKey>& keys = rows ? s_.rkeys : s_.ckeys;
  if (powers_) {
    a.powers = powers_->get(grid_, ts_, rows, fp);
  } else {
    a.powers = std::make_shared<AxisPowers>(AxisPowers::make(grid_, ts_, rows, fp));
  }
  Eigen::MatrixXd V(n, static_cast<Eigen::Index>(keys.size()));
  a.powers->fill(keys, n, V);
  factor_gram(rows ? fr_ : fc_, V, a.FV, a.gram);
  return a;
}

double SubsetProblem::eval(const FieldParams& fp, int k, Frame* mean) const {
  using Mat = Eigen::MatrixXd;
  Axis r = axis(true, fp), c = axis(false, fp);
  const int nr = grid_.rows - 2, nc = grid_.cols - 2;
  const int m = s_.size();
  Mat alpha;
  const double lml = subset_likelihood(s_, r.gram, c.gram, a2_, nv_, memory_, mean ? &alpha : nullptr);
  if (!std::isfinite(lml)) return lml;
  if (mean) {
    // The memory weighs each measurement by its covariance with step k: exp(-|k - k_j| / lambda).
    const int last = m > 0 ? s_.k.back() : 0;
    const std::vector<double> decay = memory_decay(memory_, std::max(k, last));
    // K V = F (F^T V) on each axis.
    Mat rKV(nr, r.FV.cols()), cKV(nc, c.FV.cols());
    dense::gemm(false, false, 1.0, fr_, r.FV, 0.0, rKV);
    dense::gemm(false, false, 1.0, fc_, c.FV, 0.0, cKV);
    Mat Y = Mat::Zero(static_cast<Eigen::Index>(s_.rf.size()), nc);
    for (int j = 0; j < m; ++j) {
      const size_t ju = static_cast<size_t>(j);
      const double w = alpha(j, 0) * decay[static_cast<size_t>(std::abs(k - s_.k[ju]))];
      Y.row(s_.lr[ju]) += w * cKV.col(s_.lc[ju]).transpose();
    }
    Mat z0(nr, nc), tmp(nr, nc), zk(nr, nc);
    dense::gemm(false, false, a2_, rKV, Y, 0.0, z0);
    dense::gemm(false, false, 1.0, r.powers->power(k), z0, 0.0, tmp);
    dense::gemm(false, true, 1.0, tmp, c.powers->power(k), 0.0, zk);
    *mean = Frame::Zero(grid_.rows, grid_.cols);
    mean->block(1, 1, nr, nc) = zk.array();
  }
  return lml;
}

const Eigen::MatrixXd& SubsetProblem::axis_gram(bool rows, const FieldParams& fp) {
  std::vector<AxisGram>& grams = rows ? row_grams_ : col_grams_;
  const double v = rows ? fp.v.x() : fp.v.y();
  for (const AxisGram& a : grams)
    if (a.theta == fp.theta && a.v == v) return a.gram;
  // At most 12 kept (the Laplace covariance's points need 6 an axis), the oldest dropped.
  if (grams.size() >= 12) grams.erase(grams.begin());
  grams.push_back(AxisGram{fp.theta, v, axis(rows, fp).gram});
  return grams.back().gram;
}

double SubsetProblem::eval_reusing(const FieldParams& fp) {
  const Eigen::MatrixXd& Pr = axis_gram(true, fp);
  const Eigen::MatrixXd& Pc = axis_gram(false, fp);
  return subset_likelihood(s_, Pr, Pc, a2_, nv_, memory_, nullptr);
}

}  // namespace adfield
