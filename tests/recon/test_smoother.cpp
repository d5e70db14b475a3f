// The smoother (lib/recon/smoother.*) against a dense direct solve, its calibration on fields
// drawn from its prior, the lattice variance and the prior's fit and memory. The propagator it
// is built on is tested in test_propagator.cpp.
#include <catch2/catch.hpp>

#include <random>

#include <Eigen/Dense>

#include "common/errors.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"
#include "recon/propagator.hpp"
#include "recon/smoother.hpp"

using namespace adfield;
using Mat = Eigen::MatrixXd;

namespace {
// Row-major vec of the interior of a frame (index i * nc + c), and back.
Eigen::VectorXd interior_vec(const Frame& f) {
  const int nr = static_cast<int>(f.rows()) - 2, nc = static_cast<int>(f.cols()) - 2;
  Eigen::VectorXd v(nr * nc);
  for (int i = 0; i < nr; ++i)
    for (int c = 0; c < nc; ++c) v(i * nc + c) = f(i + 1, c + 1);
  return v;
}
Frame from_interior(const Eigen::VectorXd& v, const Grid& g) {
  Frame f = Frame::Zero(g.rows, g.cols);
  const int nc = g.cols - 2;
  for (int i = 0; i < g.rows - 2; ++i)
    for (int c = 0; c < nc; ++c) f(i + 1, c + 1) = v(i * nc + c);
  return f;
}
Mat se(int n, double len) {
  Mat K(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) K(i, j) = std::exp(-(i - j) * (i - j) / (2 * len * len));
  return K;
}
// The measurement functional at a (possibly fractional) position, as a frame of bilinear weights.
Frame functional(const Grid& g, Vec2 q) {
  Frame e = Frame::Zero(g.rows, g.cols);
  const int r0 = static_cast<int>(std::floor(q.x())), c0 = static_cast<int>(std::floor(q.y()));
  const double fr = q.x() - r0, fc = q.y() - c0;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) {
      const int r = r0 + a, c = c0 + b;
      if (r < 0 || r >= g.rows || c < 0 || c >= g.cols) continue;
      e(r, c) += (a ? fr : 1 - fr) * (b ? fc : 1 - fc);
    }
  return e;
}
struct Obs {
  int k;
  std::vector<Vec2> pos;
  std::vector<double> y;
};
}  // namespace

TEST_CASE("the smoother equals a dense direct solve of the same problem", "[recon][smoother]") {
  // memory 0: the PDE alone; memory 4 steps: the space-time prior, S = (H K H^T) .* D + nv I with
  // D[j, l] = exp(-|k_j - k_l| / 4), and the mean and variance at k weigh measurement j by
  // exp(-|k - k_j| / 4).
  const double memory = GENERATE(0.0, 4.0);
  // Both axes' powers in closed form (cell Peclet numbers |v| dx / theta 0.5 and 0.7), and at
  // theta = 0.25 the columns' past 2 (2.24): their binary powers beside the rows' closed form.
  const double theta = GENERATE(0.8, 0.25);
  INFO("memory " << memory << ", theta " << theta);
  const Grid g{12, 15, 0.8};
  const FieldParams p{theta, Vec2(0.5, -0.7)};
  const double ts = 0.2, sigma = 0.3, len = 3.0, amp = 4.0;
  const Propagator prop(g, p, ts);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ur(0.0, g.rows - 1), uc(0.0, g.cols - 1);
  std::normal_distribution<double> n01;
  // Observations at steps 0, 1, 3, 6, ...: integer cells, fractional positions and a boundary one.
  std::vector<Obs> obs;
  for (int k : {0, 1, 3, 6, 10, 15}) {
    Obs o{k, {}, {}};
    o.pos = {Vec2(std::round(ur(rng)), std::round(uc(rng))), Vec2(ur(rng), uc(rng)), Vec2(ur(rng), uc(rng)),
             Vec2(0.0, uc(rng))};
    for (size_t i = 0; i < o.pos.size(); ++i) o.y.push_back(3.0 * n01(rng));
    obs.push_back(o);
  }
  // Dense: H's rows are adjoint(functional) (the measurement at step k reads forward(z0, k)).
  const int nr = g.rows - 2, nc = g.cols - 2, N = nr * nc;
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> ys;
  std::vector<int> ks;
  for (const Obs& o : obs)
    for (size_t i = 0; i < o.pos.size(); ++i) {
      rows.push_back(interior_vec(prop.adjoint(functional(g, o.pos[i]), o.k)));
      ys.push_back(o.y[i]);
      ks.push_back(o.k);
    }
  const int m = static_cast<int>(rows.size());
  auto decay = [&](int lag) { return memory > 0 ? std::exp(-std::abs(lag) / memory) : 1.0; };
  Mat H(m, N), D(m, m);
  for (int j = 0; j < m; ++j) H.row(j) = rows[static_cast<size_t>(j)].transpose();
  for (int j = 0; j < m; ++j)
    for (int l = 0; l < m; ++l) D(j, l) = decay(ks[static_cast<size_t>(j)] - ks[static_cast<size_t>(l)]);
  Mat K(N, N);
  const Mat Kr = se(nr, len), Kc = se(nc, len);
  for (int i = 0; i < nr; ++i)
    for (int c = 0; c < nc; ++c)
      for (int i2 = 0; i2 < nr; ++i2)
        for (int c2 = 0; c2 < nc; ++c2) K(i * nc + c, i2 * nc + c2) = amp * amp * Kr(i, i2) * Kc(c, c2);
  SmootherParams sp;
  sp.fit = false;
  sp.length = len;
  sp.amplitude = amp;
  sp.memory = memory;
  sp.sd_plume_gain = 0.0;  // the stationary prior's variance (the plume's is checked below)
  const double nv = sigma * sigma + sp.nugget * amp * amp;
  const Mat S = (H * K * H.transpose()).cwiseProduct(D) + nv * Mat::Identity(m, m);
  const Eigen::Map<const Eigen::VectorXd> y(ys.data(), m);
  const Eigen::LLT<Mat> llt(S);
  const Eigen::VectorXd alpha = llt.solve(y);
  const double lml = -0.5 * y.dot(alpha) - 0.5 * 2.0 * Mat(llt.matrixL()).diagonal().array().log().sum() -
                     0.5 * m * std::log(2 * M_PI);

  // The smoother, fed in three batches with solves in between (the incremental factor).
  auto feed = [&](Smoother& s) {
    s.set_field_params(p);
    for (size_t b = 0; b < obs.size(); ++b) {
      s.add(obs[b].k, obs[b].pos, obs[b].y);
      if (b == 1 || b == 3) s.solve();
    }
  };
  Smoother sm(g, ts, sigma, sp);
  feed(sm);
  CHECK(sm.rebuilds() == 1);  // one factorisation; the rest were row extensions
  SmootherParams sp_plume = sp;
  sp_plume.sd_plume_gain = 0.7;
  Smoother plume(g, ts, sigma, sp_plume);
  feed(plume);
  SmootherParams sp_background = sp_plume;
  sp_background.sd_background = 0.6;
  Smoother background(g, ts, sigma, sp_background);
  feed(background);
  const double scale = (K * H.transpose() * alpha).cwiseAbs().maxCoeff();
  for (int k : {0, 7, 15, 22}) {
    INFO("k = " << k);
    // F_k: the propagator over k steps, column by column; G = cov(z(k), y) = F_k K H^T diag(d_k).
    Mat F(N, N);
    for (int j = 0; j < N; ++j) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(N);
      e(j) = 1.0;
      F.col(j) = interior_vec(prop.forward(from_interior(e, g), k));
    }
    Eigen::VectorXd dk(m);
    for (int j = 0; j < m; ++j) dk(j) = decay(k - ks[static_cast<size_t>(j)]);
    const Mat G = F * K * H.transpose() * dk.asDiagonal();
    const Frame want = from_interior(G * alpha, g);
    const Frame got = sm.mean(k);
    CHECK((got - want).abs().maxCoeff() < 1e-10 * scale);
    const Eigen::VectorXd var = (F * K * F.transpose() - G * llt.solve(G.transpose())).diagonal();
    const Frame got_var = sm.variance_exact(k);
    CHECK((interior_vec(got_var) - var).cwiseAbs().maxCoeff() < 1e-9 * amp * amp);
    // The plume's amplitude (sd_plume_gain): the prior z = d g, d = sqrt(1 + (gain u / a)^2) at
    // each point from the stationary posterior mean u there (at the measurements S's fitted
    // values y - nv alpha, at the cells G alpha), so S~ = D_m (S - nv I) D_m + nv I and
    // cov(z(k), y) = D_k G D_m.
    const double gain = 0.7;
    const Eigen::VectorXd um = y - nv * alpha, uk = G * alpha;
    const Eigen::VectorXd dm = (1.0 + (gain * um / amp).array().square()).sqrt().matrix();
    const Eigen::VectorXd dc = (1.0 + (gain * uk / amp).array().square()).sqrt().matrix();
    const Mat St = dm.asDiagonal() * (S - nv * Mat::Identity(m, m)) * dm.asDiagonal() + nv * Mat::Identity(m, m);
    const Mat Gt = dc.asDiagonal() * G * dm.asDiagonal();
    const Eigen::VectorXd var_plume = dc.array().square().matrix().cwiseProduct((F * K * F.transpose()).diagonal()) -
                                      (Gt * Eigen::LLT<Mat>(St).solve(Gt.transpose())).diagonal();
    CHECK((interior_vec(plume.variance_exact(k)) - var_plume).cwiseAbs().maxCoeff() < 1e-9 * amp * amp);
    // ... and away from the plume a fraction b of the amplitude (sd_background): d = sqrt(b^2 + ...).
    const double b2 = 0.36;
    const Eigen::VectorXd bm = (b2 + (gain * um / amp).array().square()).sqrt().matrix();
    const Eigen::VectorXd bc = (b2 + (gain * uk / amp).array().square()).sqrt().matrix();
    const Mat Sb = bm.asDiagonal() * (S - nv * Mat::Identity(m, m)) * bm.asDiagonal() + nv * Mat::Identity(m, m);
    const Mat Gb = bc.asDiagonal() * G * bm.asDiagonal();
    const Eigen::VectorXd var_background =
        bc.array().square().matrix().cwiseProduct((F * K * F.transpose()).diagonal()) -
        (Gb * Eigen::LLT<Mat>(Sb).solve(Gb.transpose())).diagonal();
    CHECK((interior_vec(background.variance_exact(k)) - var_background).cwiseAbs().maxCoeff() < 1e-9 * amp * amp);
    CHECK((var_background - var_plume).cwiseAbs().maxCoeff() > 1e-4 * amp * amp);
    CHECK((background.mean(k) == got).all());
    CHECK((plume.mean(k) == got).all());
    CHECK((plume.variance(k, false) == sm.variance(k)).all());          // the stationary one, unreported
    CHECK((var_plume - var).cwiseAbs().maxCoeff() > 1e-4 * amp * amp);  // the check is not blind to it
  }
  CHECK(std::abs(sm.log_marginal_likelihood() - lml) < 1e-9 * std::abs(lml));
  // A change of theta rebuilds the factor with new propagators; going back restores the answer.
  const Frame before = sm.mean(15);
  sm.set_field_params(FieldParams{1.5, Vec2(0.0, 0.3)});
  CHECK((sm.mean(15) - before).abs().maxCoeff() > 1e-3 * scale);
  sm.set_field_params(p);
  CHECK((sm.mean(15) - before).abs().maxCoeff() < 1e-10 * scale);
  CHECK(sm.rebuilds() == 3);
  // A memory changes the answer (the check above is not blind to it).
  SmootherPrior other = sm.prior();
  other.memory = memory > 0 ? 0.0 : 4.0;
  sm.set_prior(other);
  CHECK((sm.mean(15) - before).abs().maxCoeff() > 1e-3 * scale);
}

TEST_CASE("the smoother's uncertainty is calibrated on fields drawn from its prior", "[recon][smoother]") {
  // Fields drawn from the prior, propagated and measured along a sweep: the truth falls inside
  // +-2 posterior standard deviations about 95 % of the time.
  const Grid g{30, 34, 0.8};
  const FieldParams p{0.5, Vec2(0.4, 0.3)};
  const double ts = 0.1, sigma = 0.2, len = 4.0, amp = 3.0;
  const Propagator prop(g, p, ts);
  const int nr = g.rows - 2, nc = g.cols - 2;
  const Mat Lr = Eigen::LLT<Mat>(se(nr, len) + 1e-9 * Mat::Identity(nr, nr)).matrixL();
  const Mat Lc = Eigen::LLT<Mat>(se(nc, len) + 1e-9 * Mat::Identity(nc, nc)).matrixL();
  SmootherParams sp;
  sp.fit = false;
  sp.length = len;
  sp.amplitude = amp;
  sp.variance_stride = 1;
  sp.memory = 0;  // the fields are drawn from the PDE's prior, which never forgets
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01;
  int inside = 0, total = 0;
  double lml_true = 0, lml_wrong = 0;
  for (int draw = 0; draw < 6; ++draw) {
    Mat E(nr, nc);
    for (int i = 0; i < E.size(); ++i) E.data()[i] = n01(rng);
    Frame z = Frame::Zero(g.rows, g.cols);
    z.block(1, 1, nr, nc) = (amp * Lr * E * Lc.transpose()).array();
    Smoother sm(g, ts, sigma, sp), wrong(g, ts, sigma, sp);
    sm.set_field_params(p);
    wrong.set_field_params(FieldParams{0.5, Vec2(-0.4, -0.3)});
    const int T = 60;
    for (int k = 0; k <= T; ++k) {
      const Frame zk = prop.forward(z, k);
      // A 2 x 2 formation sweeping the rows.
      const int r = 3 + (k / 3) % 24, c = 5 + (k % 3) * 9;
      std::vector<Vec2> pos{Vec2(r, c), Vec2(r, c + 6), Vec2(r + 3, c), Vec2(r + 3, c + 6)};
      std::vector<double> y;
      for (const Vec2& q : pos) y.push_back(zk(static_cast<int>(q.x()), static_cast<int>(q.y())) + sigma * n01(rng));
      sm.add(k, pos, y);
      wrong.add(k, pos, y);
    }
    const Frame mu = sm.mean(T), var = sm.variance(T), zt = prop.forward(z, T);
    for (int i = 1; i < g.rows - 1; ++i)
      for (int c = 1; c < g.cols - 1; ++c) {
        ++total;
        if (std::abs(zt(i, c) - mu(i, c)) <= 2.0 * std::sqrt(var(i, c))) ++inside;
      }
    lml_true += sm.log_marginal_likelihood();
    lml_wrong += wrong.log_marginal_likelihood();
  }
  const double share = double(inside) / total;
  INFO("coverage " << share);
  CHECK(share > 0.92);
  CHECK(share < 0.985);
  // The marginal likelihood prefers the true drift to its reverse.
  CHECK(lml_true > lml_wrong + 10.0);
}

TEST_CASE("the lattice variance is close to the exact one and the prior fit raises the likelihood",
          "[recon][smoother]") {
  const Grid g{40, 40, 0.8};
  const FieldParams p{1.0, Vec2(0.6, -0.8)};
  Frame z = gaussian_blobs(g, {{17, 21, 20.0, 6, 8}});
  apply_dirichlet(z);
  const Propagator prop(g, p, 0.1);
  SmootherParams sp;
  sp.length = 8.0;
  sp.amplitude = 10.0;
  Smoother sm(g, 0.1, 0.1, sp);
  sm.set_field_params(p);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  for (int k = 0; k <= 80; ++k) {
    const Frame zk = prop.forward(z, k);
    const int r = 6 + k / 4, c = 8 + (k % 20);
    std::vector<Vec2> pos{Vec2(r - 3, c - 3), Vec2(r - 3, c + 3), Vec2(r + 3, c - 3), Vec2(r + 3, c + 3)};
    std::vector<double> y;
    for (const Vec2& q : pos) y.push_back(zk(static_cast<int>(q.x()), static_cast<int>(q.y())) + 0.1 * n01(rng));
    sm.add(k, pos, y);
  }
  const Frame exact = sm.variance_exact(80), approx = sm.variance(80);
  REQUIRE(sm.variance_stride() == 2);
  INFO("variance max " << exact.maxCoeff() << ", mean " << exact.mean() << "; error max "
                       << (exact - approx).abs().maxCoeff() << ", mean " << (exact - approx).abs().mean()
                       << "; std error max " << (exact.sqrt() - approx.sqrt()).abs().maxCoeff());
  // Bilinear between lattice points: worst next to a measurement, where the variance dips
  // sharply (here 19 % of the largest variance); 5 % on average.
  CHECK((exact - approx).abs().maxCoeff() < 0.25 * exact.maxCoeff());
  CHECK((exact - approx).abs().mean() < 0.1 * exact.mean());
  const double before = sm.log_marginal_likelihood();
  const double per = sm.fit_prior();
  CHECK(std::isfinite(per));
  const double after = sm.log_marginal_likelihood();
  INFO("prior " << sm.prior().length << " cells, amplitude " << sm.prior().amplitude << "; lml " << before << " -> "
                << after);
  CHECK(after > before);
  // Same inputs, same answer.
  Smoother again(g, 0.1, 0.1, sp);
  again.set_field_params(p);
  CHECK_THROWS_AS(again.add(3, {Vec2(1, 1)}, {1.0, 2.0}), ParameterError);
  CHECK_THROWS_AS(again.add(3, {Vec2(-1, 1)}, {1.0}), ParameterError);
  CHECK_THROWS_AS(again.add(3, {Vec2(1, 1)}, {NAN}), ParameterError);
  again.add(3, {Vec2(1, 1)}, {1.0});
  CHECK_THROWS_AS(again.add(2, {Vec2(1, 1)}, {1.0}), ParameterError);
}

TEST_CASE("the prior's memory forgets what a wrong drift cannot explain and keeps what the right one can",
          "[recon][smoother]") {
  // A blob drifting at v = (0.6, -0.8) under theta = 1, measured by a 2 x 2 formation sweeping the
  // rows for 120 steps. Explained with v = 0 (before identification) the fitted memory is finite
  // (here about 600 steps) and the map at the last step is closer to the truth than without one
  // (0.42 against 0.77); explained with the true drift the fit forgets nothing (0.005).
  const Grid g{40, 40, 0.8};
  const FieldParams truth{1.0, Vec2(0.6, -0.8)};
  Frame z = gaussian_blobs(g, {{17, 24, 20.0, 5, 5}});
  apply_dirichlet(z);
  const Propagator prop(g, truth, 0.1);
  std::normal_distribution<double> n01;
  const int T = 120;
  auto run = [&](const FieldParams& used, bool memory, double* fitted) {
    SmootherParams sp;
    sp.fit_memory = memory;
    sp.memory = memory ? sp.memory : 0.0;
    Smoother sm(g, 0.1, 0.1, sp);
    sm.set_field_params(used);
    std::mt19937_64 r(7);
    for (int k = 0; k <= T; ++k) {
      const Frame zk = prop.forward(z, k);
      const int row = 4 + (k / 4) % 30, c = 4 + (k % 4) * 8;
      std::vector<Vec2> pos{Vec2(row, c), Vec2(row, c + 4), Vec2(row + 3, c), Vec2(row + 3, c + 4)};
      std::vector<double> y;
      for (const Vec2& q : pos) y.push_back(zk(static_cast<int>(q.x()), static_cast<int>(q.y())) + 0.1 * n01(r));
      sm.add(k, pos, y);
      if (k == 30 || k == 60 || k == T) sm.fit_prior();
    }
    *fitted = sm.prior().memory;
    const Frame zt = prop.forward(z, T);
    return (sm.mean(T) - zt).abs().sum() / zt.abs().sum();
  };
  double lam_wrong = 0, lam_none = 0, lam_right = 0;
  const double with_memory = run(FieldParams{0.0, Vec2::Zero()}, true, &lam_wrong);
  const double without = run(FieldParams{0.0, Vec2::Zero()}, false, &lam_none);
  const double right = run(truth, true, &lam_right);
  INFO("v = 0: e/sum|z| " << with_memory << " with memory " << lam_wrong << " steps, " << without
                          << " without; true v: " << right << ", memory " << lam_right);
  CHECK(lam_none == 0.0);
  CHECK(lam_wrong > 0.0);  // finite (0 is never)
  CHECK(with_memory < 0.7 * without);
  CHECK((lam_right == 0.0 || lam_right > 5.0 * lam_wrong));
  CHECK(right < 0.5 * with_memory);
}

TEST_CASE("the fitted amplitude stays within a multiple of the largest measurement", "[recon][smoother]") {
  // Pure noise read again and again at the same cells, with no model error to explain it: the
  // likelihood escapes to a huge amplitude whose nugget (a fraction of a^2) poses as the noise.
  // The bound keeps a within amplitude_data_max times the largest |y|.
  const Grid g{20, 20, 1.0};
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n01;
  auto fitted = [&](double data_max) {
    SmootherParams sp;
    sp.fit_model_error = false;
    sp.fit_memory = false;
    sp.memory = 0;
    sp.nugget = 1e-4;
    sp.amplitude_data_max = data_max;
    Smoother sm(g, 0.1, 0.001, sp);
    std::mt19937_64 r(2);
    double ymax = 0;
    for (int k = 0; k < 40; ++k) {
      std::vector<double> y;
      for (int i = 0; i < 4; ++i) y.push_back(n01(r));
      for (double v : y) ymax = std::max(ymax, std::abs(v));
      sm.add(k, {Vec2(5, 5), Vec2(5, 12), Vec2(12, 5), Vec2(12, 12)}, y);
    }
    sm.fit_prior();
    return std::make_pair(sm.prior().amplitude, ymax);
  };
  const auto [free_a, ymax] = fitted(0.0);
  const auto [bound_a, ymax2] = fitted(4.0);
  INFO("amplitude " << free_a << " unbounded, " << bound_a << " bounded; largest |y| " << ymax);
  CHECK(free_a > 4.0 * ymax);
  CHECK(bound_a <= 4.0 * ymax2 * (1 + 1e-12));
}
