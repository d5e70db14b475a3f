#include "recon/smoother.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/clock.hpp"
#include "common/errors.hpp"
#include "recon/dense.hpp"
#include "recon/factor_vectors.hpp"
#include "recon/kernel.hpp"
#include "recon/param_uncertainty.hpp"
#include "recon/prior_fit.hpp"
#include "recon/propagator.hpp"

namespace adfield {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;

// Lattice of interior indices 0, s, 2s, ... and n - 1.
std::vector<int> lattice(int n, int s) {
  std::vector<int> out;
  for (int i = 0; i < n; i += s) out.push_back(i);
  if (out.back() != n - 1) out.push_back(n - 1);
  return out;
}

// n x |I| matrix of linear interpolation from the lattice points I to every index.
Eigen::MatrixXd interpolation(int n, const std::vector<int>& I) {
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(I.size()));
  size_t p = 0;
  for (int i = 0; i < n; ++i) {
    while (p + 1 < I.size() && I[p + 1] <= i) ++p;
    if (I[p] == i || p + 1 == I.size()) {
      R(i, static_cast<Eigen::Index>(p)) = 1.0;
      continue;
    }
    const double f = double(i - I[p]) / double(I[p + 1] - I[p]);
    R(i, static_cast<Eigen::Index>(p)) = 1.0 - f;
    R(i, static_cast<Eigen::Index>(p + 1)) = f;
  }
  return R;
}
}  // namespace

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
    : grid_(grid), ts_(ts), sigma_(sigma), p_(params) {
  grid.validate("smoother");
  require_finite_positive("smoother", "ts", ts);
  require_finite_nonnegative("smoother", "sigma", sigma);
  params.validate("smoother");
  dense::single_thread();
  nr_ = grid.rows - 2;
  nc_ = grid.cols - 2;
  prior_ = SmootherPrior{p_.length, p_.amplitude, p_.model_sd, p_.memory};
  kr_ = se_kernel(nr_, prior_.length);
  kc_ = se_kernel(nc_, prior_.length);
  set_field_params(FieldParams{0.0, Vec2::Zero()});  // ar_ is empty: computes the exponentials
}

double Smoother::noise_var() const {
  return sigma_ * sigma_ + prior_.model_sd * prior_.model_sd + p_.nugget * prior_.amplitude * prior_.amplitude;
}

int Smoother::variance_stride() const {
  if (p_.variance_stride > 0) return p_.variance_stride;
  return std::max(1, static_cast<int>(std::lround(prior_.length / 4.0)));
}

void Smoother::set_field_params(const FieldParams& p) {
  if (!ar_.size() || p.theta != params_.theta || p.v != params_.v) {
    p.validate("smoother");
    params_ = p;
    const Propagator prop(grid_, params_, ts_);
    ar_ = prop.row_step();
    ac_ = prop.col_step();
    pow_k_ = 0;
    pow_r_ = Mat::Identity(nr_, nr_);
    pow_c_ = Mat::Identity(nc_, nc_);
    bins_r_.clear();
    bins_c_.clear();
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
  if (prior.length != prior_.length) {
    kr_ = se_kernel(nr_, prior.length);
    kc_ = se_kernel(nc_, prior.length);
    prod_r_ = prod_c_ = 0;
    m_fact_ = 0;
  }
  require_finite_nonnegative("smoother", "model_sd", prior.model_sd);
  require_finite_nonnegative("smoother", "memory", prior.memory);
  if (prior.amplitude != prior_.amplitude || prior.model_sd != prior_.model_sd || prior.memory != prior_.memory)
    m_fact_ = 0;
  prior_ = prior;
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
  }
}

void Smoother::powers_to(int k) {
  // Ar^k from the last one times Ar^d (d = the jump, cached: the episode solves at a fixed
  // interval); from scratch when k goes back.
  if (k == pow_k_) return;
  if (k < pow_k_) {
    pow_r_ = matrix_power(ar_, k);
    pow_c_ = matrix_power(ac_, k);
  } else {
    const int d = k - pow_k_;
    if (d != jump_d_) {
      jump_r_ = matrix_power(ar_, d);
      jump_c_ = matrix_power(ac_, d);
      jump_d_ = d;
    }
    Mat tr(nr_, nr_), tc(nc_, nc_);
    dense::gemm(false, false, 1.0, pow_r_, jump_r_, 0.0, tr);
    pow_r_.swap(tr);
    dense::gemm(false, false, 1.0, pow_c_, jump_c_, 0.0, tc);
    pow_c_.swap(tc);
  }
  pow_k_ = k;
}

void Smoother::compute_vectors() {
  U_.ensure(nr_, static_cast<int>(row_f_.size()));
  W_.ensure(nc_, static_cast<int>(col_f_.size()));
  auto keys = [](const std::vector<Factor>& t, int from) { return std::vector<Factor>(t.begin() + from, t.end()); };
  const int new_r = static_cast<int>(row_f_.size()) - vec_r_, new_c = static_cast<int>(col_f_.size()) - vec_c_;
  if (new_r > 0) fill_factors(bins_r_, ar_, keys(row_f_, vec_r_), nr_, U_.buf.block(0, vec_r_, nr_, new_r));
  if (new_c > 0) fill_factors(bins_c_, ac_, keys(col_f_, vec_c_), nc_, W_.buf.block(0, vec_c_, nc_, new_c));
  vec_r_ = static_cast<int>(row_f_.size());
  vec_c_ = static_cast<int>(col_f_.size());
}

void Smoother::refresh_products() {
  // UK = K U and P = U^T K U, extended by the factors added since the last call.
  auto grow = [](const Mat& K, Grow& V, Grow& VK, Grow& P, int& done, int total, int n) {
    if (done == total) return;
    VK.ensure(n, total);
    P.ensure(total, total);
    const int add = total - done;
    dense::gemm(false, false, 1.0, K, V.buf.block(0, done, n, add), 0.0, VK.buf.block(0, done, n, add));
    dense::gemm(true, false, 1.0, V.buf.block(0, 0, n, total), VK.buf.block(0, done, n, add), 0.0,
                P.buf.block(0, done, total, add));
    P.buf.block(done, 0, add, done) = P.buf.block(0, done, done, add).transpose();
    done = total;
  };
  grow(kr_, U_, UK_, Pr_, prod_r_, vec_r_, nr_);
  grow(kc_, W_, WK_, Pc_, prod_c_, vec_c_, nc_);
}

double Smoother::cov(int j, int l) const {
  const Measurement &a = meas_[static_cast<size_t>(j)], &b = meas_[static_cast<size_t>(l)];
  return prior_.amplitude * prior_.amplitude * Pr_.buf(a.rf, b.rf) * Pc_.buf(a.cf, b.cf) *
         decay_[static_cast<size_t>(std::abs(a.k - b.k))];
}

void Smoother::ensure_decay(int max_lag) {
  if (decay_memory_ == prior_.memory && static_cast<int>(decay_.size()) > max_lag) return;
  // Grown by doubling as the episode goes on; remade at the same length when the memory changes.
  const int have = static_cast<int>(decay_.size());
  decay_ = memory_decay(prior_.memory, std::max(max_lag, decay_memory_ == prior_.memory ? 2 * have : have - 1));
  decay_memory_ = prior_.memory;
}

void Smoother::factor_all() {
  const int m = measurements();
  L_.ensure(m, m);
  const double nv = noise_var();
  for (int l = 0; l < m; ++l)
    for (int j = l; j < m; ++j) L_.buf(j, l) = cov(j, l) + (j == l ? nv : 0.0);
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

Frame Smoother::mean(int k) {
  if (k < 0) throw ParameterError("smoother: step " + std::to_string(k) + " < 0");
  solve();
  const auto t0 = Clock::now();
  Frame out = Frame::Zero(grid_.rows, grid_.cols);
  const int m = measurements();
  if (m > 0) {
    Mat alpha = b_;
    dense::trsm_left_lower(L_.buf.topLeftCorner(m, m), alpha, true);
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

void Smoother::lattice_reduction(int k, const std::vector<int>& I, const std::vector<int>& J, Mat& var) {
  // Prior variance at step k: a^2 (A Kr A^T)[i, i] (B Kc B^T)[c, c] with A = Ar^k, B = Ac^k;
  // the reduction g^T S^{-1} g = |L^{-1} g|^2 with g_j = a^2 (A Kr u_j)[i] (B Kc w_j)[c].
  const int m = measurements(), ni = static_cast<int>(I.size()), nj = static_cast<int>(J.size());
  powers_to(k);
  const Mat& pr = pow_r_;
  const Mat& pc = pow_c_;
  Mat AI(ni, nr_), BJ(nj, nc_);
  for (int a = 0; a < ni; ++a) AI.row(a) = pr.row(I[static_cast<size_t>(a)]);
  for (int b = 0; b < nj; ++b) BJ.row(b) = pc.row(J[static_cast<size_t>(b)]);
  Mat AK(ni, nr_), BK(nj, nc_);
  dense::gemm(false, false, 1.0, AI, kr_, 0.0, AK);
  dense::gemm(false, false, 1.0, BJ, kc_, 0.0, BK);
  const Eigen::VectorXd prior_r = (AK.array() * AI.array()).rowwise().sum();
  const Eigen::VectorXd prior_c = (BK.array() * BJ.array()).rowwise().sum();
  const double a2 = prior_.amplitude * prior_.amplitude;
  var = a2 * prior_r * prior_c.transpose();
  if (m == 0) return;
  Mat Br(ni, vec_r_), Bc(nj, vec_c_);
  dense::gemm(false, false, 1.0, AI, UK_.buf.leftCols(vec_r_), 0.0, Br);
  dense::gemm(false, false, 1.0, BJ, WK_.buf.leftCols(vec_c_), 0.0, Bc);
  ensure_decay(std::max(k, meas_.back().k));
  Mat G(m, ni * nj);
  for (int a = 0; a < ni; ++a)
    for (int b = 0; b < nj; ++b) {
      double* g = G.col(a * nj + b).data();
      for (int j = 0; j < m; ++j) {
        const Measurement& q = meas_[static_cast<size_t>(j)];
        g[j] = a2 * Br(a, q.rf) * Bc(b, q.cf) * decay_[static_cast<size_t>(std::abs(k - q.k))];
      }
    }
  dense::trsm_left_lower(L_.buf.topLeftCorner(m, m), G, false);
  const Eigen::VectorXd red = G.colwise().squaredNorm().transpose();
  for (int a = 0; a < ni; ++a)
    for (int b = 0; b < nj; ++b) var(a, b) = std::max(0.0, var(a, b) - red(a * nj + b));
}

Frame Smoother::variance(int k) {
  if (k < 0) throw ParameterError("smoother: step " + std::to_string(k) + " < 0");
  solve();
  const auto t0 = Clock::now();
  const int s = variance_stride();
  const std::vector<int> I = lattice(nr_, s), J = lattice(nc_, s);
  Mat v;
  lattice_reduction(k, I, J, v);
  const Mat full = interpolation(nr_, I) * v * interpolation(nc_, J).transpose();
  Frame out = Frame::Zero(grid_.rows, grid_.cols);
  out.block(1, 1, nr_, nc_) = full.array();
  seconds_variance += since(t0);
  return out;
}

Frame Smoother::variance_exact(int k) {
  solve();
  std::vector<int> I(static_cast<size_t>(nr_)), J(static_cast<size_t>(nc_));
  for (int i = 0; i < nr_; ++i) I[static_cast<size_t>(i)] = i;
  for (int j = 0; j < nc_; ++j) J[static_cast<size_t>(j)] = j;
  Mat v;
  lattice_reduction(k, I, J, v);
  Frame out = Frame::Zero(grid_.rows, grid_.cols);
  out.block(1, 1, nr_, nc_) = v.array();
  return out;
}

double Smoother::log_marginal_likelihood() {
  solve();
  const int m = measurements();
  return -0.5 * b_.squaredNorm() - 0.5 * logdet_ - 0.5 * m * kLog2Pi;
}

FitSubset Smoother::fit_subset() const { return make_fit_subset(meas_, row_f_, col_f_, p_.fit_max_measurements); }

SubsetProblem Smoother::subset_problem(const FitSubset& s, bool memory) const {
  return SubsetProblem(grid_, ts_, s, kr_, kc_, prior_.amplitude * prior_.amplitude, noise_var(),
                       memory ? prior_.memory : 0.0);
}

Eigen::Matrix3d Smoother::parameter_covariance(const FieldParams& p) {
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset();
  SubsetProblem prob = subset_problem(sub, false);
  const Eigen::Matrix3d cov = laplace_covariance([&](const FieldParams& fp) { return prob.eval_reusing(fp); }, p);
  seconds_variance += since(t0);
  return cov;
}

int Smoother::best_start(const std::vector<FieldParams>& candidates, double theta_max, double v_max) {
  if (candidates.size() < 2 || measurements() == 0) return 0;
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset();
  const SubsetProblem prob = subset_problem(sub, false);
  int best = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < candidates.size(); ++i) {
    const FieldParams& c = candidates[i];
    if (!(c.theta > 0 && c.theta <= theta_max) || !(c.v.norm() <= v_max)) continue;
    const double value = prob.eval(c);
    if (value > best_value) best_value = value, best = static_cast<int>(i);
  }
  seconds_marginal += since(t0);
  return best;
}

double Smoother::subset_log_likelihood(const FieldParams& p) {
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset();
  const double lml = subset_problem(sub, false).eval(p);
  seconds_marginal += since(t0);
  return lml;
}

Frame Smoother::parameter_variance(int k, const FieldParams& p, const Eigen::Matrix3d& cov) {
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset();
  const SubsetProblem prob = subset_problem(sub, true);
  const Frame var = delta_method_variance([&](const FieldParams& fp, Frame* mean) { return prob.eval(fp, k, mean); }, p,
                                          cov, grid_.rows, grid_.cols);
  seconds_variance += since(t0);
  return var;
}

Smoother::ParamFit Smoother::fit_field_params(const FieldParams& start, double theta_max, double v_max,
                                              int max_evaluations, double simplex_scale) {
  if (measurements() == 0) {
    ParamFit out;
    out.params = start;
    return out;
  }
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset();
  const SubsetProblem prob = subset_problem(sub, false);
  const ParamFit out = adfield::fit_field_params([&](const FieldParams& fp) { return prob.eval(fp); }, sub.size(),
                                                 start, theta_max, v_max, max_evaluations, simplex_scale);
  seconds_marginal += since(t0);
  return out;
}

double Smoother::fit_prior() {
  const int m = measurements();
  if (m == 0) return NAN;
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset();
  SmootherParams bounds = p_;
  if (p_.amplitude_data_max > 0) {
    double ymax = 0;
    for (const Measurement& q : meas_) ymax = std::max(ymax, std::abs(q.y));
    bounds.amplitude_max = std::clamp(p_.amplitude_data_max * ymax, p_.amplitude_min, p_.amplitude_max);
  }
  const PriorSearch fit = adfield::fit_prior(sub, U_.buf, W_.buf, sigma_, bounds, prior_, fits_ == 0);
  fit_evals_ += fit.evaluations;
  ++fits_;
  // A prior that moved by less than fit_tolerance is kept (no refactorisation).
  const SmootherPrior& next = fit.prior;
  const double tol = p_.fit_tolerance;
  auto moved = [tol](double a, double b) { return std::abs(a / b - 1.0) > tol; };
  // A memory that changes between never (0) and a finite one has moved.
  const bool memory_moved =
      (next.memory > 0) != (prior_.memory > 0) || (next.memory > 0 && moved(next.memory, prior_.memory));
  if (moved(next.length, prior_.length) || moved(next.amplitude, prior_.amplitude) ||
      (p_.fit_model_error && (prior_.model_sd <= 0 || moved(next.model_sd, prior_.model_sd))) ||
      (p_.fit_memory && memory_moved))
    set_prior(next);
  seconds_fit += since(t0);
  return fit.lml;
}

}  // namespace adfield
