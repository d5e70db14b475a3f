#include "recon/smoother.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <limits>
#include <cmath>
#include <string>

#include "common/errors.hpp"
#include "common/clock.hpp"
#include "recon/dense.hpp"
#include "recon/propagator.hpp"

namespace adfield {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;

Eigen::MatrixXd se_kernel(int n, double length) {
  Eigen::MatrixXd K(n, n);
  const double s = 1.0 / (2.0 * length * length);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) K(i, j) = std::exp(-s * double(i - j) * double(i - j));
  return K;
}

// KV = K V and P = V^T K V: a factor block's kernel products and Gram matrix.
void gram(const Eigen::MatrixXd& K, const Eigen::MatrixXd& V, Eigen::MatrixXd& KV, Eigen::MatrixXd& P) {
  KV.resize(K.rows(), V.cols());
  P.resize(V.cols(), V.cols());
  dense::gemm(false, false, 1.0, K, V, 0.0, KV);
  dense::gemm(true, false, 1.0, V, KV, 0.0, P);
}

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
// Factor vectors of (step, position) pairs: (A^k)^T e, e the unit vector of the cell (or the two
// bilinear weights; cells on the boundary ring contribute nothing), as products of the binary
// powers A^(2^j) over the bits of k (bins, filled as needed). Batched: for each bit, one matrix
// product over every factor whose step has that bit set. Writes columns [0, count) of out.
struct FactorKey {
  int k;
  double pos;
};
void fill_factors(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, const std::vector<FactorKey>& keys,
                  int n, Eigen::Ref<Eigen::MatrixXd> out) {
  const int f = static_cast<int>(keys.size());
  int kmax = 0;
  for (int i = 0; i < f; ++i) {
    const FactorKey& q = keys[static_cast<size_t>(i)];
    auto col = out.col(i);
    col.setZero();
    const int i0 = static_cast<int>(std::floor(q.pos));
    const double w = q.pos - i0;
    for (int t = 0; t < 2; ++t) {
      const int cell = i0 + t;
      const double wt = t == 0 ? 1.0 - w : w;
      if (wt != 0.0 && cell >= 1 && cell <= n) col(cell - 1) += wt;
    }
    kmax = std::max(kmax, q.k);
  }
  if (bins.empty()) bins.push_back(step);
  std::vector<int> idx;
  Eigen::MatrixXd in, res;
  for (int j = 0; (kmax >> j) > 0; ++j) {
    while (static_cast<int>(bins.size()) <= j) {
      Eigen::MatrixXd sq(n, n);
      dense::gemm(false, false, 1.0, bins.back(), bins.back(), 0.0, sq);
      bins.push_back(std::move(sq));
    }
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
}  // namespace

void SmootherParams::validate(const char* where) const {
  require_finite_positive(where, "smoother length", length);
  require_finite_positive(where, "smoother amplitude", amplitude);
  require_finite_positive(where, "smoother length_min", length_min);
  require_finite_positive(where, "smoother amplitude_min", amplitude_min);
  require_finite(where, "smoother length_max", length_max);
  require_finite(where, "smoother amplitude_max", amplitude_max);
  if (length_max < length_min || amplitude_max < amplitude_min)
    throw ParameterError(std::string(where) + ": smoother bounds need min <= max");
  if (fit_max_measurements < 8)
    throw ParameterError(std::string(where) + ": smoother fit_max_measurements must be >= 8");
  if (variance_stride < 0) throw ParameterError(std::string(where) + ": smoother variance_stride must be >= 0");
  require_finite_nonnegative(where, "smoother nugget", nugget);
  require_finite_nonnegative(where, "smoother fit_tolerance", fit_tolerance);
  require_finite_nonnegative(where, "smoother model_sd", model_sd);
  require_finite_positive(where, "smoother model_sd_min", model_sd_min);
  require_finite(where, "smoother model_sd_max", model_sd_max);
  if (model_sd_max < model_sd_min) throw ParameterError(std::string(where) + ": smoother bounds need min <= max");
}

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
  prior_ = SmootherPrior{p_.length, p_.amplitude, p_.model_sd};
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
  if (prior.amplitude != prior_.amplitude || prior.model_sd != prior_.model_sd) m_fact_ = 0;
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
      throw ParameterError("smoother: measurement at (" + fmt_num(q.x()) + ", " + fmt_num(q.y()) + ") = " +
                           fmt_num(values[i]) + " is not finite or not on the grid");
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
  auto keys = [](const std::vector<Factor>& t, size_t from) {
    std::vector<FactorKey> out;
    for (size_t i = from; i < t.size(); ++i) out.push_back(FactorKey{t[i].k, t[i].pos});
    return out;
  };
  const int new_r = static_cast<int>(row_f_.size()) - vec_r_, new_c = static_cast<int>(col_f_.size()) - vec_c_;
  if (new_r > 0) fill_factors(bins_r_, ar_, keys(row_f_, static_cast<size_t>(vec_r_)), nr_, U_.buf.block(0, vec_r_, nr_, new_r));
  if (new_c > 0) fill_factors(bins_c_, ac_, keys(col_f_, static_cast<size_t>(vec_c_)), nc_, W_.buf.block(0, vec_c_, nc_, new_c));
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
  return prior_.amplitude * prior_.amplitude * Pr_.buf(a.rf, b.rf) * Pc_.buf(a.cf, b.cf);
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
    Mat Y = Mat::Zero(vec_r_, nc_);
    for (int j = 0; j < m; ++j) {
      const Measurement& q = meas_[static_cast<size_t>(j)];
      Y.row(q.rf) += alpha(j, 0) * WK_.buf.col(q.cf).transpose();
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
  Mat G(m, ni * nj);
  for (int a = 0; a < ni; ++a)
    for (int b = 0; b < nj; ++b) {
      double* g = G.col(a * nj + b).data();
      for (int j = 0; j < m; ++j) {
        const Measurement& q = meas_[static_cast<size_t>(j)];
        g[j] = a2 * Br(a, q.rf) * Bc(b, q.cf);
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

double Smoother::subset_likelihood(const Subset& s, const Mat& Pr, const Mat& Pc, double a2, double nv,
                                   Mat* alpha) const {
  // S = a2 Pr[lr, lr] .* Pc[lc, lc] + nv I over the subset, its Cholesky factor and log p(y_s);
  // with alpha, also S^{-1} y_s.
  const int m = static_cast<int>(s.subset.size());
  Mat S(m, m);
  for (int l = 0; l < m; ++l)
    for (int j = l; j < m; ++j)
      S(j, l) = a2 * Pr(s.lr[static_cast<size_t>(j)], s.lr[static_cast<size_t>(l)]) *
                    Pc(s.lc[static_cast<size_t>(j)], s.lc[static_cast<size_t>(l)]) +
                (j == l ? nv : 0.0);
  if (!dense::potrf_lower(S)) return -std::numeric_limits<double>::infinity();
  Mat b(m, 1);
  for (int j = 0; j < m; ++j) b(j, 0) = meas_[static_cast<size_t>(s.subset[static_cast<size_t>(j)])].y;
  dense::trsm_left_lower(S, b, false);
  double logdet = 0;
  for (int j = 0; j < m; ++j) logdet += 2.0 * std::log(S(j, j));
  if (alpha) {
    *alpha = b;
    dense::trsm_left_lower(S, *alpha, true);
  }
  return -0.5 * b.squaredNorm() - 0.5 * logdet - 0.5 * m * kLog2Pi;
}

double Smoother::subset_lml(const Subset& s, double length, double amplitude, double model_sd, Mat* cache_r,
                            Mat* cache_c) {
  // cache_r / cache_c: the subset's U^T Kr U and W^T Kc W for this length (filled when empty).
  ++fit_evals_;
  auto products = [](const Grow& V, const std::vector<int>& idx, int n, double len, Mat& P) {
    Mat Vs(n, static_cast<Eigen::Index>(idx.size()));
    for (size_t i = 0; i < idx.size(); ++i) Vs.col(static_cast<Eigen::Index>(i)) = V.buf.col(idx[i]);
    Mat KV;
    gram(se_kernel(n, len), Vs, KV, P);
  };
  if (cache_r->size() == 0) products(U_, s.rf, nr_, length, *cache_r);
  if (cache_c->size() == 0) products(W_, s.cf, nc_, length, *cache_c);
  const double a2 = amplitude * amplitude, nv = sigma_ * sigma_ + model_sd * model_sd + p_.nugget * a2;
  return subset_likelihood(s, *cache_r, *cache_c, a2, nv, nullptr);
}

Smoother::Subset Smoother::fit_subset() const {
  // Every q-th step's measurements; rf, cf: their factors, sorted and unique; lr, lc: each
  // measurement's index into them.
  const int m = measurements();
  std::vector<int> steps;
  for (const Measurement& q : meas_)
    if (steps.empty() || steps.back() != q.k) steps.push_back(q.k);
  const int q = std::max(1, (m + p_.fit_max_measurements - 1) / p_.fit_max_measurements);
  Subset s;
  size_t si = 0;
  for (int j = 0; j < m; ++j) {
    const Measurement& x = meas_[static_cast<size_t>(j)];
    while (steps[si] != x.k) ++si;
    if (si % static_cast<size_t>(q) != 0) continue;
    s.subset.push_back(j);
    s.rf.push_back(x.rf);
    s.cf.push_back(x.cf);
  }
  std::sort(s.rf.begin(), s.rf.end());
  s.rf.erase(std::unique(s.rf.begin(), s.rf.end()), s.rf.end());
  std::sort(s.cf.begin(), s.cf.end());
  s.cf.erase(std::unique(s.cf.begin(), s.cf.end()), s.cf.end());
  for (int j : s.subset) {
    const Measurement& x = meas_[static_cast<size_t>(j)];
    s.lr.push_back(static_cast<int>(std::lower_bound(s.rf.begin(), s.rf.end(), x.rf) - s.rf.begin()));
    s.lc.push_back(static_cast<int>(std::lower_bound(s.cf.begin(), s.cf.end(), x.cf) - s.cf.begin()));
  }
  return s;
}

double Smoother::subset_eval(const FieldParams& fp, const Subset& s, int k, Frame* mean) const {
  // The subset's problem under (theta, v) = fp with the current prior: factor vectors from fp's
  // propagator, S, its Cholesky factor and the log likelihood; with mean, the posterior mean at k.
  const Propagator prop(grid_, fp, ts_);
  const int nf_r = static_cast<int>(s.rf.size()), nf_c = static_cast<int>(s.cf.size());
  const int m = static_cast<int>(s.subset.size());
  Mat Us(nr_, nf_r), Ws(nc_, nf_c);
  std::vector<Mat> br, bc;
  std::vector<FactorKey> kr, kc;
  for (int f : s.rf) kr.push_back(FactorKey{row_f_[static_cast<size_t>(f)].k, row_f_[static_cast<size_t>(f)].pos});
  for (int f : s.cf) kc.push_back(FactorKey{col_f_[static_cast<size_t>(f)].k, col_f_[static_cast<size_t>(f)].pos});
  fill_factors(br, prop.row_step(), kr, nr_, Us);
  fill_factors(bc, prop.col_step(), kc, nc_, Ws);
  Mat KU, KW, Pr, Pc, alpha;
  gram(kr_, Us, KU, Pr);
  gram(kc_, Ws, KW, Pc);
  const double a2 = prior_.amplitude * prior_.amplitude;
  const double lml = subset_likelihood(s, Pr, Pc, a2, noise_var(), mean ? &alpha : nullptr);
  if (!std::isfinite(lml)) return lml;
  if (mean) {
    Mat Y = Mat::Zero(nf_r, nc_);
    for (int j = 0; j < m; ++j) Y.row(s.lr[static_cast<size_t>(j)]) += alpha(j, 0) * KW.col(s.lc[static_cast<size_t>(j)]).transpose();
    Mat z0(nr_, nc_), tmp(nr_, nc_), zk(nr_, nc_);
    dense::gemm(false, false, a2, KU, Y, 0.0, z0);
    dense::gemm(false, false, 1.0, prop.row_power(k), z0, 0.0, tmp);
    dense::gemm(false, true, 1.0, tmp, prop.col_power(k), 0.0, zk);
    *mean = Frame::Zero(grid_.rows, grid_.cols);
    mean->block(1, 1, nr_, nc_) = zk.array();
  }
  return lml;
}

Eigen::Matrix3d Smoother::parameter_covariance(const FieldParams& p) {
  // Laplace: the inverse of minus the Hessian of the subset's log likelihood in (theta, vx, vy),
  // by finite differences (steps 2 % of theta, 0.01 in v); its eigenvalues floored so that no
  // direction is more uncertain than the bounds allow (1 in theta / theta, 1 in v).
  const auto t0 = Clock::now();
  compute_vectors();
  const Subset sub = fit_subset();
  const Eigen::Vector3d x0(p.theta, p.v.x(), p.v.y());
  const Eigen::Vector3d h(std::max(0.02 * p.theta, 1e-3), 0.01, 0.01);
  auto f = [&](const Eigen::Vector3d& x) { return subset_eval(FieldParams{std::max(x(0), 1e-6), Vec2(x(1), x(2))}, sub, -1, nullptr); };
  // Forward differences: f(x0), f(x0 + h_i e_i), f(x0 - h_i e_i), f(x0 + h_i e_i + h_j e_j): 10 evaluations.
  const double f0 = f(x0);
  Eigen::Vector3d fp, fm;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e(i) = h(i);
    fp(i) = f(x0 + e);
    fm(i) = f(x0 - e);
  }
  Eigen::Matrix3d H;
  for (int i = 0; i < 3; ++i) {
    H(i, i) = (fp(i) - 2.0 * f0 + fm(i)) / (h(i) * h(i));
    for (int j = 0; j < i; ++j) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d(i) = h(i);
      d(j) = h(j);
      H(i, j) = H(j, i) = (f(x0 + d) - fp(i) - fp(j) + f0) / (h(i) * h(j));
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(-H);
  Eigen::Vector3d lam = es.eigenvalues();
  // Information floor: at most a standard deviation of theta (or 1 in v) along any direction.
  const double floor = 1.0 / std::max({p.theta * p.theta, 1.0});
  for (int i = 0; i < 3; ++i) lam(i) = std::max(lam(i), floor);
  seconds_variance += since(t0);
  return es.eigenvectors() * lam.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

Frame Smoother::parameter_variance(int k, const FieldParams& p, const Eigen::Matrix3d& cov) {
  // Delta method along the principal axes of cov: sum_i ((mu(p + s_i) - mu(p - s_i)) / 2)^2 with
  // s_i = sqrt(lambda_i) q_i, mu the posterior mean at k of the fit subset.
  const auto t0 = Clock::now();
  compute_vectors();
  const Subset sub = fit_subset();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Frame var = Frame::Zero(grid_.rows, grid_.cols);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d step = std::sqrt(std::max(es.eigenvalues()(i), 0.0)) * es.eigenvectors().col(i);
    Frame up, down;
    const double lu = subset_eval(FieldParams{std::max(p.theta + step(0), 1e-6), p.v + step.tail<2>()}, sub, k, &up);
    const double ld = subset_eval(FieldParams{std::max(p.theta - step(0), 1e-6), p.v - step.tail<2>()}, sub, k, &down);
    if (!std::isfinite(lu) || !std::isfinite(ld)) continue;
    var += (0.5 * (up - down)).square();
  }
  seconds_variance += since(t0);
  return var;
}

Smoother::ParamFit Smoother::fit_field_params(const FieldParams& start, double theta_max, double v_max,
                                              int max_evaluations, double simplex_scale) {
  ParamFit out;
  out.params = start;
  if (measurements() == 0) return out;
  const auto t0 = Clock::now();
  const Subset sub = fit_subset();
  out.measurements = static_cast<int>(sub.subset.size());
  auto eval = [&](const Eigen::Vector3d& x) {
    const FieldParams fp{std::exp(x(0)), Vec2(x(1), x(2))};
    if (!(fp.theta <= theta_max) || fp.v.norm() > v_max) return -std::numeric_limits<double>::infinity();
    ++out.evaluations;
    return subset_eval(fp, sub, -1, nullptr);
  };
  // Nelder-Mead on (log theta, vx, vy), maximising.
  const double th0 = std::max(start.theta, 1e-3);
  std::array<Eigen::Vector3d, 4> x;
  x[0] = Eigen::Vector3d(std::log(th0), start.v.x(), start.v.y());
  for (int i = 1; i < 4; ++i) {
    x[static_cast<size_t>(i)] = x[0];
    x[static_cast<size_t>(i)](i - 1) += simplex_scale * (i == 1 ? 0.3 : 0.15);
  }
  std::array<double, 4> f;
  for (size_t i = 0; i < 4; ++i) f[i] = eval(x[i]);
  out.lml_start = f[0] / out.measurements;
  while (out.evaluations < max_evaluations) {
    std::array<size_t, 4> o{0, 1, 2, 3};
    std::sort(o.begin(), o.end(), [&](size_t a, size_t b) { return f[a] > f[b]; });
    const size_t best = o[0], worst = o[3], second = o[2];
    double size = 0;
    for (size_t i = 1; i < 4; ++i) size = std::max(size, (x[o[i]] - x[best]).cwiseAbs().maxCoeff());
    if (size < 3e-3 && std::abs(f[best] - f[worst]) < 1e-2) {
      out.converged = true;
      break;
    }
    const Eigen::Vector3d c = (x[o[0]] + x[o[1]] + x[o[2]]) / 3.0;
    const Eigen::Vector3d xr = c + (c - x[worst]);
    const double fr = eval(xr);
    if (fr > f[best]) {
      const Eigen::Vector3d xe = c + 2.0 * (c - x[worst]);
      const double fe = eval(xe);
      if (fe > fr) x[worst] = xe, f[worst] = fe;
      else x[worst] = xr, f[worst] = fr;
    } else if (fr > f[second]) {
      x[worst] = xr, f[worst] = fr;
    } else {
      const Eigen::Vector3d xc = c + 0.5 * (x[worst] - c);
      const double fc = eval(xc);
      if (fc > f[worst]) {
        x[worst] = xc, f[worst] = fc;
      } else {
        for (size_t i = 1; i < 4; ++i) {
          x[o[i]] = x[best] + 0.5 * (x[o[i]] - x[best]);
          f[o[i]] = eval(x[o[i]]);
        }
      }
    }
  }
  size_t best = 0;
  for (size_t i = 1; i < 4; ++i)
    if (f[i] > f[best]) best = i;
  out.params = FieldParams{std::exp(x[best](0)), Vec2(x[best](1), x[best](2))};
  out.lml = f[best] / out.measurements;
  seconds_marginal += since(t0);
  return out;
}

double Smoother::fit_prior() {
  const int m = measurements();
  if (m == 0) return NAN;
  const auto t0 = Clock::now();
  compute_vectors();
  const Subset sub = fit_subset();

  // Pattern search in (log l, log a[, log tau]); products cached per length.
  struct Cached {
    double length;
    Mat r, c;
  };
  std::vector<Cached> cache;
  const int dims = p_.fit_model_error ? 3 : 2;
  auto eval = [&](const std::array<double, 3>& x) {
    const double len = std::exp(x[0]), amp = std::exp(x[1]), tau = dims == 3 ? std::exp(x[2]) : prior_.model_sd;
    Cached* c = nullptr;
    for (auto& e : cache)
      if (e.length == len) c = &e;
    if (!c) {
      cache.push_back(Cached{len, Mat(), Mat()});
      c = &cache.back();
    }
    return subset_lml(sub, len, amp, tau, &c->r, &c->c);
  };
  const std::array<double, 3> lo{std::log(p_.length_min), std::log(p_.amplitude_min), std::log(p_.model_sd_min)};
  const std::array<double, 3> hi{std::log(p_.length_max), std::log(p_.amplitude_max), std::log(p_.model_sd_max)};
  const double tau0 = prior_.model_sd > 0 ? prior_.model_sd : std::max(p_.model_sd_min, 0.1 * std::max(sigma_, 0.01));
  std::array<double, 3> x{std::log(prior_.length), std::log(prior_.amplitude), std::log(tau0)};
  for (int d = 0; d < 3; ++d) x[static_cast<size_t>(d)] = std::clamp(x[static_cast<size_t>(d)], lo[static_cast<size_t>(d)], hi[static_cast<size_t>(d)]);
  double best = eval(x);
  // The first fit searches widely; later ones start near the last answer.
  std::array<double, 3> step{std::log(fits_ ? 1.2 : 1.5), std::log(fits_ ? 1.3 : 2.0), std::log(fits_ ? 1.5 : 3.0)};
  for (int iter = 0; iter < 30 && step[0] > std::log(1.04); ++iter) {
    std::array<double, 3> bx = x;
    double bv = best;
    for (int d = 0; d < dims; ++d)
      for (double sign : {1.0, -1.0}) {
        std::array<double, 3> c = x;
        const size_t u = static_cast<size_t>(d);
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
  ++fits_;
  // A prior that moved by less than fit_tolerance is kept (no refactorisation).
  const SmootherPrior next{std::exp(x[0]), std::exp(x[1]), dims == 3 ? std::exp(x[2]) : prior_.model_sd};
  const double tol = p_.fit_tolerance;
  auto moved = [tol](double a, double b) { return std::abs(a / b - 1.0) > tol; };
  if (moved(next.length, prior_.length) || moved(next.amplitude, prior_.amplitude) ||
      (dims == 3 && (prior_.model_sd <= 0 || moved(next.model_sd, prior_.model_sd))))
    set_prior(next);
  seconds_fit += since(t0);
  return best / static_cast<double>(sub.subset.size());
}

}  // namespace adfield
