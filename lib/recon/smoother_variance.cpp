// The smoother's variance: the prior variance less the data's reduction, on a lattice of cells
// interpolated to the grid (variance), or at every cell (variance_exact).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "common/errors.hpp"
#include "recon/dense.hpp"
#include "recon/smoother.hpp"

namespace adfield {

namespace {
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

void Smoother::lattice_reduction(int k, const std::vector<int>& I, const std::vector<int>& J, double amplitude,
                                 const Eigen::Ref<const Mat>& L, Mat& var, const Eigen::VectorXd* dm) {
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
  const double a2 = amplitude * amplitude;
  var = a2 * prior_r * prior_c.transpose();
  if (m == 0) return;
  Mat Br(ni, vec_r_), Bc(nj, vec_c_);
  dense::gemm(false, false, 1.0, AI, UK_.buf.leftCols(vec_r_), 0.0, Br);
  dense::gemm(false, false, 1.0, BJ, WK_.buf.leftCols(vec_c_), 0.0, Bc);
  ensure_decay(std::max(k, meas_.back().k));
  // The columns g from contiguous rows of Br, Bc (transposed) and the measurements' factors and
  // decays gathered once: the same products in the same order as reading Br, Bc across their rows
  // for every lattice point (about 2 ms of a map at m = 1204 instead of 3-4, a scratch timing).
  const Mat BrT = Br.transpose(), BcT = Bc.transpose();
  std::vector<int> rf(static_cast<size_t>(m)), cf(static_cast<size_t>(m));
  std::vector<double> dk(static_cast<size_t>(m));
  for (int j = 0; j < m; ++j) {
    const Measurement& q = meas_[static_cast<size_t>(j)];
    rf[static_cast<size_t>(j)] = q.rf, cf[static_cast<size_t>(j)] = q.cf;
    dk[static_cast<size_t>(j)] = decay_[static_cast<size_t>(std::abs(k - q.k))];
  }
  Mat G(m, ni * nj);
  for (int a = 0; a < ni; ++a) {
    const double* pr = BrT.col(a).data();
    for (int b = 0; b < nj; ++b) {
      const double* pc = BcT.col(b).data();
      double* g = G.col(a * nj + b).data();
      for (int j = 0; j < m; ++j) {
        const size_t ju = static_cast<size_t>(j);
        g[j] = a2 * pr[rf[ju]] * pc[cf[ju]] * dk[ju];
      }
      if (dm) G.col(a * nj + b).array() *= dm->array();
    }
  }
  dense::trsm_left_lower(L, G, false);
  const Eigen::VectorXd red = G.colwise().squaredNorm().transpose();
  for (int a = 0; a < ni; ++a)
    for (int b = 0; b < nj; ++b) var(a, b) = std::max(0.0, var(a, b) - red(a * nj + b));
}

void Smoother::plume_lattice_variance(int k, const std::vector<int>& I, const std::vector<int>& J, double base,
                                      Mat& var) {
  // z = d g with g the stationary prior at amplitude base and d = sqrt(b^2 + (gain u / base)^2), u
  // the posterior mean (the stationary one's) there: at the measurements their fitted values
  // y - nv S^{-1} y, at the lattice the mean at k. var = d^2 (base^2 prior - |L~^{-1} (d_j g_j)|^2),
  // L~ the factor of S~ = D K D + nv I at base (m^3 / 3 a call).
  const int m = measurements();
  const double a = prior_.amplitude, gain = p_.sd_plume_gain, b2 = p_.sd_background * p_.sd_background;
  // d^2 at a point whose mean is u.
  auto d2 = [&](double u) {
    const double x = gain * u / base;
    return b2 + x * x;
  };
  const Mat alpha = data_weights();
  const double nv = noise_var();
  Eigen::VectorXd dm(m);
  for (int j = 0; j < m; ++j) dm(j) = std::sqrt(d2(meas_[static_cast<size_t>(j)].y - nv * alpha(j, 0)));
  Mat S(m, m);
  fill_covariance((base * base) / (a * a), 0.0, S);
  for (int l = 0; l < m; ++l)
    for (int j = l; j < m; ++j) S(j, l) *= dm(j) * dm(l);
  S.diagonal().array() += noise_var(base);
  if (!dense::potrf_lower(S))
    throw ParameterError("smoother: the measurement covariance under the plume's amplitude is not positive definite");
  lattice_reduction(k, I, J, base, S, var, &dm);
  const Frame z = mean(k);
  for (size_t r = 0; r < I.size(); ++r)
    for (size_t c = 0; c < J.size(); ++c)
      var(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) *= d2(z(I[r] + 1, J[c] + 1));
}

void Smoother::lattice_variance(int k, const std::vector<int>& I, const std::vector<int>& J, bool floored, Mat& var) {
  const int m = measurements();
  const double a = prior_.amplitude, f = floored ? p_.sd_amplitude_floor() : 0.0;
  if (floored && (p_.sd_plume_gain > 0 || p_.sd_background != 1.0) && m > 0) {
    plume_lattice_variance(k, I, J, std::max(a, f), var);
    return;
  }
  if (!(f > a) || m == 0) {
    lattice_reduction(k, I, J, f > a ? f : a, L_.buf.topLeftCorner(m, m), var);
    return;
  }
  // S under amplitude f: the fitted S's prior part scaled by (f / a)^2, the noise with its nugget
  // at f. Made from scratch (m^3 / 3), only while the fitted a is below the floor.
  Mat S(m, m);
  fill_covariance((f * f) / (a * a), noise_var(f), S);
  if (!dense::potrf_lower(S))
    throw ParameterError(
        "smoother: the measurement covariance under the sd's amplitude floor is not positive definite");
  lattice_reduction(k, I, J, f, S, var);
}

Frame Smoother::variance(int k, bool floored) {
  if (k < 0) throw ParameterError("smoother: step " + std::to_string(k) + " < 0");
  solve();
  const auto t0 = Clock::now();
  const int s = variance_stride();
  const std::vector<int> I = lattice(nr_, s), J = lattice(nc_, s);
  Mat v;
  lattice_variance(k, I, J, floored, v);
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
  lattice_variance(k, I, J, true, v);
  Frame out = Frame::Zero(grid_.rows, grid_.cols);
  out.block(1, 1, nr_, nc_) = v.array();
  return out;
}

}  // namespace adfield
