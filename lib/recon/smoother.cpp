// The smoother's posterior: the prior, the measurements' factor vectors and the m x m factor
// that grows with them, and the mean. Its variance is in smoother_variance.cpp, the estimation of
// its parameters in smoother_estimation.cpp.
#include "recon/smoother.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/clock.hpp"
#include "common/errors.hpp"
#include "recon/dense.hpp"
#include "recon/factor_vectors.hpp"
#include "recon/kernel.hpp"
#include "recon/propagator.hpp"

namespace adfield {

void Smoother::Grow::ensure(int r, int c) {
  if (r > buf.rows() || c > buf.cols()) {
    Mat next = Mat::Zero(std::max<Eigen::Index>(r, r > buf.rows() ? 2 * buf.rows() : buf.rows()),
                         std::max<Eigen::Index>(c, c > buf.cols() ? 2 * buf.cols() : buf.cols()));
    next.topLeftCorner(rows, cols) = buf.topLeftCorner(rows, cols);
    buf.swap(next);
  }
  rows = r;
  cols = c;
}

Smoother::Smoother(const Grid& grid, double ts, double sigma, const SmootherParams& params)
    : grid_(grid),
      ts_(ts),
      sigma_(sigma),
      p_(params),
      powers_(AxisPowersCache::kDefaultBudget, params.closed_form_powers) {
  grid.validate("smoother");
  require_finite_positive("smoother", "ts", ts);
  require_finite_nonnegative("smoother", "sigma", sigma);
  params.validate("smoother");
  dense::single_thread();
  nr_ = grid.rows - 2;
  nc_ = grid.cols - 2;
  prior_ = SmootherPrior{p_.length, p_.amplitude, p_.model_sd, p_.memory};
  kr_ = se_kernel(nr_, prior_.length);
  kc_ = se_kernel(nc_, prior_.col_length());
  set_field_params(FieldParams{0.0, Vec2::Zero()});  // axr_ is empty: makes the powers
}

double Smoother::noise_var(double amplitude) const {
  return sigma_ * sigma_ + prior_.model_sd * prior_.model_sd + p_.nugget * amplitude * amplitude;
}

double Smoother::noise_var() const { return noise_var(prior_.amplitude); }

void Smoother::fill_covariance(double scale, double nv, Eigen::Ref<Mat> S) const {
  // cov(j, l) a column at a time: the same products in the same order as entry by entry.
  const int m = measurements();
  const double a2 = prior_.amplitude * prior_.amplitude;
  for (int l = 0; l < m; ++l) {
    const Measurement& b = meas_[static_cast<size_t>(l)];
    const double* pr = Pr_.buf.col(b.rf).data();
    const double* pc = Pc_.buf.col(b.cf).data();
    double* col = S.col(l).data();
    col[l] = scale * (a2 * pr[b.rf] * pc[b.cf] * decay_[0]) + nv;
    for (int j = l + 1; j < m; ++j) {
      const Measurement& a = meas_[static_cast<size_t>(j)];
      col[j] = scale * (a2 * pr[a.rf] * pc[a.cf] * decay_[static_cast<size_t>(std::abs(a.k - b.k))]) + 0.0;
    }
  }
}

int Smoother::variance_stride() const {
  if (p_.variance_stride > 0) return p_.variance_stride;
  return std::max(1, static_cast<int>(std::lround(std::min(prior_.length, prior_.col_length()) / 4.0)));
}

void Smoother::set_field_params(const FieldParams& p) {
  if (!axr_ || p.theta != params_.theta || p.v != params_.v) {
    p.validate("smoother");
    params_ = p;
    axr_ = powers_.get(grid_, ts_, true, params_);
    axc_ = powers_.get(grid_, ts_, false, params_);
    pow_k_ = 0;
    pow_r_ = Mat::Identity(nr_, nr_);
    pow_c_ = Mat::Identity(nc_, nc_);
    jump_d_ = -1;
    vec_r_ = vec_c_ = prod_r_ = prod_c_ = m_fact_ = 0;
  }
}

void Smoother::reserve(int m) {
  if (m <= L_.buf.rows()) return;
  Mat next = Mat::Zero(m, m);
  next.topLeftCorner(L_.rows, L_.cols) = L_.buf.topLeftCorner(L_.rows, L_.cols);
  L_.buf.swap(next);
}

void Smoother::set_prior(const SmootherPrior& prior) {
  require_finite_positive("smoother", "length", prior.length);
  require_finite_positive("smoother", "amplitude", prior.amplitude);
  require_finite_nonnegative("smoother", "length_col", prior.length_col);
  if (prior.length != prior_.length) {
    kr_ = se_kernel(nr_, prior.length);
    fr_.resize(0, 0);
    prod_r_ = 0;
    m_fact_ = 0;
  }
  if (prior.col_length() != prior_.col_length()) {
    kc_ = se_kernel(nc_, prior.col_length());
    fc_.resize(0, 0);
    prod_c_ = 0;
    m_fact_ = 0;
  }
  require_finite_nonnegative("smoother", "model_sd", prior.model_sd);
  require_finite_nonnegative("smoother", "memory", prior.memory);
  if (prior.amplitude != prior_.amplitude || prior.model_sd != prior_.model_sd || prior.memory != prior_.memory)
    m_fact_ = 0;
  prior_ = prior;
  ++prior_version_;
}

int Smoother::factor(std::vector<Factor>& table, int k, double pos) {
  for (int i = static_cast<int>(table.size()) - 1; i >= 0 && table[static_cast<size_t>(i)].k == k; --i)
    if (table[static_cast<size_t>(i)].pos == pos) return i;
  table.push_back(Factor{k, pos});
  return static_cast<int>(table.size()) - 1;
}

void Smoother::add(int k, const std::vector<Vec2>& positions, const std::vector<double>& values) {
  if (positions.size() != values.size())
    throw ParameterError("smoother: " + std::to_string(positions.size()) + " positions but " +
                         std::to_string(values.size()) + " values");
  if (k < 0 || (!meas_.empty() && k < meas_.back().k))
    throw ParameterError("smoother: step " + std::to_string(k) + " after step " +
                         std::to_string(meas_.empty() ? -1 : meas_.back().k) + " (steps must not decrease)");
  for (size_t i = 0; i < positions.size(); ++i) {
    const Vec2& q = positions[i];
    if (!std::isfinite(q.x()) || !std::isfinite(q.y()) || !std::isfinite(values[i]) || q.x() < 0 || q.y() < 0 ||
        q.x() > grid_.rows - 1 || q.y() > grid_.cols - 1)
      throw ParameterError("smoother: measurement at (" + fmt_num(q.x()) + ", " + fmt_num(q.y()) +
                           ") = " + fmt_num(values[i]) + " is not finite or not on the grid");
    meas_.push_back(Measurement{k, factor(row_f_, k, q.x()), factor(col_f_, k, q.y()), values[i]});
    max_abs_y_ = std::max(max_abs_y_, std::abs(values[i]));
  }
}

void Smoother::powers_to(int k) {
  // Ar^k in closed form; where that does not hold, from the last one times Ar^d (d = the jump,
  // cached: the episode solves at a fixed interval), from scratch when k goes back.
  if (k == pow_k_) return;
  const int d = k - pow_k_;
  auto advance = [&](AxisPowers& ax, Mat& pw, Mat& jump) {
    if (ax.kernel) {
      pw = ax.kernel->power(k);
    } else if (d < 0) {
      pw = matrix_power(ax.step, k);
    } else {
      if (d != jump_d_) jump = matrix_power(ax.step, d);
      Mat t(pw.rows(), pw.cols());
      dense::gemm(false, false, 1.0, pw, jump, 0.0, t);
      pw.swap(t);
    }
  };
  advance(*axr_, pow_r_, jump_r_);
  advance(*axc_, pow_c_, jump_c_);
  if (d > 0) jump_d_ = d;
  pow_k_ = k;
}

void Smoother::compute_vectors() {
  U_.ensure(nr_, static_cast<int>(row_f_.size()));
  W_.ensure(nc_, static_cast<int>(col_f_.size()));
  auto keys = [](const std::vector<Factor>& t, int from) { return std::vector<Factor>(t.begin() + from, t.end()); };
  const int new_r = static_cast<int>(row_f_.size()) - vec_r_, new_c = static_cast<int>(col_f_.size()) - vec_c_;
  if (new_r > 0) axr_->fill(keys(row_f_, vec_r_), nr_, U_.buf.block(0, vec_r_, nr_, new_r));
  if (new_c > 0) axc_->fill(keys(col_f_, vec_c_), nc_, W_.buf.block(0, vec_c_, nc_, new_c));
  vec_r_ = static_cast<int>(row_f_.size());
  vec_c_ = static_cast<int>(col_f_.size());
}

const Eigen::MatrixXd& Smoother::kernel_factor_of(bool rows) const {
  // An isotropic prior on a square grid has one kernel for both axes (kc_ is kr_ to the bit), so
  // its factor is made once.
  if (!rows && nc_ == nr_ && prior_.col_length() == prior_.length) return kernel_factor_of(true);
  Mat& f = rows ? fr_ : fc_;
  if (f.size() == 0) f = kernel_factor(rows ? kr_ : kc_);
  return f;
}

void Smoother::refresh_products() {
  // Under K = F F^T (kernel_factor_of): FU = F^T U, UK = F FU and P = U^T K U = FU^T FU, extended
  // by the factors added since the last call (from scratch, P is FU's syrk).
  auto grow = [](const Mat& F, Grow& V, Grow& FV, Grow& VK, Grow& P, int& done, int total, int n) {
    if (done == total) return;
    const int r = static_cast<int>(F.cols());
    FV.ensure(r, total);
    VK.ensure(n, total);
    P.ensure(total, total);
    const int add = total - done;
    dense::gemm(true, false, 1.0, F, V.buf.block(0, done, n, add), 0.0, FV.buf.block(0, done, r, add));
    dense::gemm(false, false, 1.0, F, FV.buf.block(0, done, r, add), 0.0, VK.buf.block(0, done, n, add));
    if (done == 0) {
      dense::gram_tn(FV.buf.block(0, 0, r, total), P.buf.block(0, 0, total, total));
    } else {
      dense::gemm(true, false, 1.0, FV.buf.block(0, 0, r, total), FV.buf.block(0, done, r, add), 0.0,
                  P.buf.block(0, done, total, add));
      P.buf.block(done, 0, add, done) = P.buf.block(0, done, done, add).transpose();
    }
    done = total;
  };
  grow(kernel_factor_of(true), U_, FU_, UK_, Pr_, prod_r_, vec_r_, nr_);
  grow(kernel_factor_of(false), W_, FW_, WK_, Pc_, prod_c_, vec_c_, nc_);
}

double Smoother::cov(int j, int l) const {
  const Measurement &a = meas_[static_cast<size_t>(j)], &b = meas_[static_cast<size_t>(l)];
  return prior_.amplitude * prior_.amplitude * Pr_.buf(a.rf, b.rf) * Pc_.buf(a.cf, b.cf) *
         decay_[static_cast<size_t>(std::abs(a.k - b.k))];
}

void Smoother::set_map_memory_cap(double steps) {
  require_finite_nonnegative("smoother", "map memory cap", steps);
  if (steps == map_memory_cap_) return;
  const double before = map_memory();
  map_memory_cap_ = steps;
  if (map_memory() != before) m_fact_ = 0;
}

double Smoother::map_memory() const {
  const double m = prior_.memory, cap = map_memory_cap_;
  return cap > 0 && (m == 0 || m > cap) ? cap : m;
}

void Smoother::ensure_decay(int max_lag) {
  const double memory = map_memory();
  if (decay_memory_ == memory && static_cast<int>(decay_.size()) > max_lag) return;
  // Grown by doubling as the episode goes on; remade at the same length when the memory changes.
  const int have = static_cast<int>(decay_.size());
  decay_ = memory_decay(memory, std::max(max_lag, decay_memory_ == memory ? 2 * have : have - 1));
  decay_memory_ = memory;
}

void Smoother::factor_all() {
  const int m = measurements();
  L_.ensure(m, m);
  fill_covariance(1.0, noise_var(), L_.buf.topLeftCorner(m, m));
  if (!dense::potrf_lower(L_.buf.topLeftCorner(m, m)))
    throw ParameterError("smoother: the measurement covariance is not positive definite (raise the nugget)");
  b_.resize(m);
  for (int j = 0; j < m; ++j) b_(j) = meas_[static_cast<size_t>(j)].y;
  Mat bm = b_;
  dense::trsm_left_lower(L_.buf.topLeftCorner(m, m), bm, false);
  b_ = bm.col(0);
  logdet_ = 0;
  for (int j = 0; j < m; ++j) logdet_ += 2.0 * std::log(L_.buf(j, j));
  m_fact_ = m;
  ++rebuilds_;
}

void Smoother::extend() {
  // [S11 S12; S21 S22] = [L11 0; L21 L22][L11 0; L21 L22]^T: L21 = S21 L11^{-T},
  // L22 = chol(S22 - L21 L21^T); b2 = L22^{-1} (y2 - L21 b1).
  const int m0 = m_fact_, m = measurements(), n = m - m0;
  L_.ensure(m, m);
  auto B = L_.buf.block(m0, 0, n, m0);
  auto D = L_.buf.block(m0, m0, n, n);
  const double nv = noise_var();
  for (int l = 0; l < m0; ++l)
    for (int j = 0; j < n; ++j) B(j, l) = cov(m0 + j, l);
  for (int l = 0; l < n; ++l)
    for (int j = 0; j < n; ++j) D(j, l) = cov(m0 + j, m0 + l) + (j == l ? nv : 0.0);
  dense::trsm_right_lower_trans(L_.buf.topLeftCorner(m0, m0), B);
  dense::gemm(false, true, -1.0, B, B, 1.0, D);
  if (!dense::potrf_lower(D))
    throw ParameterError("smoother: the measurement covariance is not positive definite (raise the nugget)");
  Eigen::VectorXd b2(n);
  for (int j = 0; j < n; ++j) b2(j) = meas_[static_cast<size_t>(m0 + j)].y;
  b2 -= Mat(B) * b_;
  Mat bm = b2;
  dense::trsm_left_lower(D, bm, false);
  b_.conservativeResize(m);
  b_.tail(n) = bm.col(0);
  for (int j = 0; j < n; ++j) logdet_ += 2.0 * std::log(D(j, j));
  m_fact_ = m;
}

void Smoother::solve() {
  const auto t0 = Clock::now();
  compute_vectors();
  refresh_products();
  const int m = measurements();
  if (m > 0) ensure_decay(meas_.back().k - meas_.front().k);
  if (m_fact_ == 0 && m > 0)
    factor_all();
  else if (m > m_fact_)
    extend();
  seconds_factor += since(t0);
}

Smoother::Mat Smoother::data_weights() const {
  Mat alpha = b_;
  dense::trsm_left_lower(L_.buf.topLeftCorner(measurements(), measurements()), alpha, true);
  return alpha;
}

Frame Smoother::mean(int k) {
  if (k < 0) throw ParameterError("smoother: step " + std::to_string(k) + " < 0");
  solve();
  const auto t0 = Clock::now();
  Frame out = Frame::Zero(grid_.rows, grid_.cols);
  const int m = measurements();
  if (m > 0) {
    const Mat alpha = data_weights();
    // Z0 = a^2 UK Y with Y[rf_j, :] += alpha_j WK[:, cf_j]^T.
    ensure_decay(std::max(k, meas_.back().k));
    Mat Y = Mat::Zero(vec_r_, nc_);
    for (int j = 0; j < m; ++j) {
      const Measurement& q = meas_[static_cast<size_t>(j)];
      const double w = alpha(j, 0) * decay_[static_cast<size_t>(std::abs(k - q.k))];
      Y.row(q.rf) += w * WK_.buf.col(q.cf).transpose();
    }
    Mat z0(nr_, nc_), tmp(nr_, nc_), zk(nr_, nc_);
    dense::gemm(false, false, prior_.amplitude * prior_.amplitude, UK_.buf.leftCols(vec_r_), Y, 0.0, z0);
    powers_to(k);
    dense::gemm(false, false, 1.0, pow_r_, z0, 0.0, tmp);
    dense::gemm(false, true, 1.0, tmp, pow_c_, 0.0, zk);
    out.block(1, 1, nr_, nc_) = zk.array();
  }
  seconds_mean += since(t0);
  return out;
}

}  // namespace adfield
