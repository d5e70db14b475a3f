#pragma once
// The PDE-constrained smoother (docs/recon.md): the field that best explains every measurement
// so far under dz/dt = theta lap z - v . grad z, with a Gaussian prior on z(., 0).
//
// Model. z(., 0) on the interior cells is Z0 ~ N(0, a^2 Kr (x) Kc), Kr[i, j] =
// exp(-(i - j)^2 / (2 l^2)) in cells (squared-exponential, separable); the ring is 0 (Dirichlet).
// z(., k) = Ar^k Z0 Ac^kT with the propagator of propagator.hpp, exact for the solver's spatial
// discretisation. A measurement at step k and cell position (rho, gamma) is
//   p = u^T Z0 w + n,   u = (Ar^k)^T e_rho,  w = (Ac^k)^T e_gamma,  n ~ N(0, sigma^2),
// where e_rho is the unit vector of the row (or its two bilinear weights at a fractional row).
// With all m measurements y, the covariance S = H K H^T + sigma^2 I has the entries
//   S_jl = a^2 (u_j^T Kr u_l)(w_j^T Kc w_l) + sigma^2 delta_jl,
// a product of two 1-D quadratic forms, so the m x m system is assembled and Cholesky-factored
// densely. With a memory lambda the prior covariance of measurements at steps k, k' is also
// multiplied by exp(-|k - k'| / lambda) (a space-time prior: the field departs from the PDE with
// theta, v, and old measurements say less about now), and the mean and variance at step k weigh
// measurement j by exp(-|k - k_j| / lambda). The posterior mean at step k is z(., k) = Ar^k (a^2 sum_j alpha_j Kr u_j
// w_j^T Kc) Ac^kT with alpha = S^{-1} y; its variance is the prior's minus g^T S^{-1} g per cell.
//
// Measurements are added step by step; the factor grows by rows (exact, no refactorisation)
// until theta, v or the prior change, which rebuilds it from all measurements.
//
// This class is the posterior (the factor and its growth, the mean, the lattice variance); the
// rest lives in one file per concern and works on the fit subset (subset.hpp):
//   kernel.hpp            the prior's kernel and Gram products
//   factor_vectors.hpp    (A^k)^T e by binary powers
//   prior_fit.hpp         l, a, tau by the marginal likelihood (pattern search)
//   marginal.hpp          theta, v by the marginal likelihood (Nelder-Mead, a Newton polish)
//   param_uncertainty.hpp their Laplace covariance and its share of the map (delta method)
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "field/types.hpp"
#include "recon/marginal.hpp"
#include "recon/smoother_params.hpp"
#include "recon/subset.hpp"

namespace adfield {

class Smoother {
 public:
  using Mat = Eigen::MatrixXd;

  /// Throws ParameterError on invalid grid, ts, sigma or params.
  Smoother(const Grid& grid, double ts, double sigma, const SmootherParams& params);

  /// Measurements at step k (k never smaller than at the previous call). Positions are (row, col)
  /// in cells; a fractional position is read bilinearly, one on the boundary ring reads 0.
  void add(int k, const std::vector<Vec2>& positions, const std::vector<double>& values);
  /// Reserves room for m measurements (the factor is m x m), avoiding copies as it grows.
  void reserve(int m);
  /// Sets theta and v; a change marks the factor for a rebuild.
  void set_field_params(const FieldParams& p);
  void set_prior(const SmootherPrior& prior);
  const SmootherPrior& prior() const { return prior_; }
  /// The map's memory (the factor, mean and variance; not the fits, whose likelihoods keep the
  /// prior's) is at most `steps`: the prior's own when that is shorter, else `steps` (0: the
  /// prior's own). A change marks the factor for a rebuild.
  void set_map_memory_cap(double steps);
  /// The memory the map uses, steps (0: never forgets).
  double map_memory() const;
  const FieldParams& field_params() const { return params_; }

  /// Maximises the log marginal likelihood over (l, a) within the bounds (a pattern search in
  /// log l, log a from the current prior) on every q-th step's measurements, q the smallest that
  /// keeps at most fit_max_measurements; sets the prior and returns the log likelihood per
  /// measurement of the subset. Does nothing (returns NaN) with no measurements.
  double fit_prior();
  /// The marginal likelihood as an estimator of theta and v: maximises log p(y | theta, v, l, a)
  /// over (log theta, v) by Nelder-Mead from start, with the current prior, on the fit subset
  /// (every q-th step). Leaves the smoother's own theta, v unchanged.
  using ParamFit = adfield::ParamFit;
  /// The first simplex spans 0.3 in log theta and 0.15 in v, times simplex_scale.
  ParamFit fit_field_params(const FieldParams& start, double theta_max, double v_max, int max_evaluations = 120,
                            double simplex_scale = 1.0);
  /// The marginal estimator by Newton steps: newton_polish (marginal.hpp) on the fit subset from
  /// start, at most max_steps steps, each step's ten points sharing their axes' parts
  /// (SubsetProblem::eval_reusing). converged: the last step's predicted gain was below 0.01 nats;
  /// else the caller should go on with the simplex (fit_field_params).
  ParamFit newton_field_params(const FieldParams& start, double theta_max, double v_max, int max_steps);
  /// An estimate polished on a larger subset (every q-th step, at most polish_max_measurements, or
  /// final_polish_max_measurements when final_step and that is > 0): one step of newton_polish
  /// (marginal.hpp) from p, or, before the last step with the fit subset's Hessian at p at hand
  /// (polish_scaled_hessian), newton_step_with_hessian with that Hessian scaled by the subsets'
  /// sizes. Returns p unchanged (no evaluations) when polishing is off or that subset is no larger
  /// than the fit's.
  ParamFit polish_field_params(const FieldParams& p, double theta_max, double v_max, bool final_step = false);
  /// The candidate with the largest subset_log_likelihood among those within theta_max, v_max
  /// (the first when none is): where fit_field_params should start. Index into candidates.
  int best_start(const std::vector<FieldParams>& candidates, double theta_max, double v_max);
  /// subset_log_likelihood at each candidate (-inf outside theta in (0, theta_max], |v| <= v_max),
  /// the points sharing their axes' parts (SubsetProblem::eval_reusing).
  std::vector<double> subset_log_likelihoods(const std::vector<FieldParams>& candidates, double theta_max,
                                             double v_max);
  /// log p(y_s | theta, v = p) of the fit subset under the PDE alone (memory 0), as the marginal
  /// estimator's likelihood: the value fit_field_params maximises, times the subset's size.
  double subset_log_likelihood(const FieldParams& p);
  /// The uncertainty of theta, v (Laplace): the inverse of minus the Hessian of the fit subset's
  /// log likelihood in (theta, vx, vy) at p, by finite differences, each direction's standard
  /// deviation capped at max(theta, 1). At a point where newton_field_params (or this) already
  /// made that Hessian, with the same measurements and prior, it is reused (hessians_reused).
  Eigen::Matrix3d parameter_covariance(const FieldParams& p);
  /// The map's variance from theta, v's (delta method along cov's principal axes: the mean at k of
  /// the fit subset at p +- one standard deviation); added to variance(k) by the episode loop.
  Frame parameter_variance(int k, const FieldParams& p, const Eigen::Matrix3d& cov);
  /// Brings the factor up to date with every measurement added.
  void solve();

  /// Posterior mean at step k (k past the last measurement is a forecast). Calls solve().
  Frame mean(int k);
  /// Posterior variance at step k, exact at every stride-th interior cell (and the last) and
  /// bilinear between; 0 on the boundary ring. Calls solve(). floored: under a prior amplitude of
  /// at least SmootherParams::sd_amplitude_floor() (the fitted one when that is larger); false:
  /// under the fitted amplitude.
  Frame variance(int k, bool floored = true);
  /// Posterior variance at every interior cell, exactly (for tests and small grids).
  Frame variance_exact(int k);
  /// log p(y | theta, v, l, a) of all measurements. Calls solve().
  double log_marginal_likelihood();
  /// log p(y | z = 0) of all measurements: each one the sensor's noise alone, N(0, sigma^2), no
  /// field anywhere (0 with no measurements; -inf with sigma = 0 and a measurement not 0).
  double log_likelihood_empty() const;
  /// Whether the measurements are better explained by no field at all than by the prior: the
  /// empty map's likelihood above the marginal likelihood (a Bayes factor above 1 for the empty
  /// field, equal prior odds). Calls solve(); false with no measurements.
  bool favours_empty();

  int measurements() const { return static_cast<int>(meas_.size()); }
  /// The fit subset's size (every q-th step's measurements, at most fit_max_measurements).
  int fit_subset_size() const { return fit_subset(p_.fit_max_measurements).size(); }
  /// The largest |measurement| so far (0 before any).
  double max_abs_measurement() const { return max_abs_y_; }
  int variance_stride() const;
  int rebuilds() const { return rebuilds_; }
  int fit_evaluations() const { return fit_evals_; }
  /// parameter_covariance calls answered from a Hessian already made (the search's last stencil).
  int hessians_reused() const { return hessians_reused_; }
  /// Wall time spent, for the split reports.
  double seconds_factor = 0, seconds_mean = 0, seconds_variance = 0, seconds_fit = 0, seconds_marginal = 0;

 private:
  using Measurement = SmootherMeasurement;
  using Factor = FactorKey;
  // A matrix with spare capacity that keeps its contents when it grows.
  struct Grow {
    Mat buf;
    int rows = 0, cols = 0;
    void ensure(int r, int c);
    Eigen::Block<Mat> use() { return buf.topLeftCorner(rows, cols); }
  };

  int factor(std::vector<Factor>& table, int k, double pos);
  void powers_to(int k);
  void compute_vectors();
  void refresh_products();
  void factor_all();
  void extend();
  double noise_var() const;
  double noise_var(double amplitude) const;  // sigma^2 + tau^2 + the nugget at that amplitude
  // The lower triangle of S with its prior part times scale and nv on the diagonal.
  void fill_covariance(double scale, double nv, Eigen::Ref<Mat> S) const;
  double cov(int j, int l) const;
  void ensure_decay(int max_lag);
  // alpha = S^{-1} y from the factor (the mean's weights of the measurements).
  Mat data_weights() const;
  // The variance at the lattice I x J at step k under amplitude a whose S has the lower Cholesky
  // factor L (the fitted prior's L_, or one made at the floor).
  // dm (when not null): measurement j's covariances scaled by dm[j] (a non-stationary amplitude's
  // factors, those L was made with).
  void lattice_reduction(int k, const std::vector<int>& I, const std::vector<int>& J, double a,
                         const Eigen::Ref<const Mat>& L, Mat& var, const Eigen::VectorXd* dm = nullptr);
  // lattice_variance under sd_plume_gain: the amplitude factors at the measurements (from their
  // posterior means) and at the lattice (from the mean at k), S made again with them.
  void plume_lattice_variance(int k, const std::vector<int>& I, const std::vector<int>& J, double base, Mat& var);
  // variance()'s and variance_exact()'s: the lattice under the fitted amplitude, or under
  // sd_amplitude_floor() when that is larger (a factor of that S made for the call).
  void lattice_variance(int k, const std::vector<int>& I, const std::vector<int>& J, bool floored, Mat& var);
  FitSubset fit_subset(int max_measurements) const;
  SubsetProblem subset_problem(const FitSubset& s, bool memory) const;
  // newton_polish on every q-th step's measurements (at most max_measurements), timed as the
  // marginal estimator's.
  ParamFit newton_on_subset(int max_measurements, const FieldParams& start, double theta_max, double v_max,
                            int max_steps);

  Grid grid_;
  double ts_, sigma_;
  SmootherParams p_;
  SmootherPrior prior_;
  FieldParams params_;
  int nr_, nc_;
  // The 1-D operators' powers at params_ (axis_powers.hpp: the closed form, or the one-step
  // exponentials and their binary powers), from powers_.
  std::shared_ptr<AxisPowers> axr_, axc_;
  int pow_k_ = 0;
  Mat pow_r_, pow_c_;  // Ar^pow_k_, Ac^pow_k_ (for the mean and the variance at a step)
  int jump_d_ = -1;
  Mat jump_r_, jump_c_;  // Ar^jump_d_, Ac^jump_d_ (where the closed form does not hold)
  std::vector<Measurement> meas_;
  double max_abs_y_ = 0;  // the largest |y| in meas_
  std::vector<Factor> row_f_, col_f_;
  Grow U_, W_;    // factor vectors u (nr x nfr), w (nc x nfc)
  Grow FU_, FW_;  // Fr^T U, Fc^T W (Kr = Fr Fr^T, Kc = Fc Fc^T: kernel_factor_of)
  Grow UK_, WK_;  // Kr U, Kc W
  Grow Pr_, Pc_;  // U^T Kr U, W^T Kc W
  Mat kr_, kc_;
  // kernel_factor(kr_), kernel_factor(kc_) (kernel.hpp) for the products and the fit subsets,
  // made when first asked after a length changed (empty until then).
  mutable Mat fr_, fc_;
  const Mat& kernel_factor_of(bool rows) const;
  std::vector<double> decay_;  // memory_decay(map_memory(), lag) by lag
  double decay_memory_ = -1;   // the memory decay_ was made for
  double map_memory_cap_ = 0;  // set_map_memory_cap's (0: none)
  Grow L_;                     // lower Cholesky factor of S (m_fact x m_fact)
  Eigen::VectorXd b_;          // L^{-1} y
  double logdet_ = 0;
  int vec_r_ = 0, vec_c_ = 0;    // factors whose vectors are computed
  int prod_r_ = 0, prod_c_ = 0;  // factors whose products are in FU_/UK_/Pr_ (FW_/WK_/Pc_)
  int m_fact_ = 0;               // measurements in the factor
  int rebuilds_ = 0, fit_evals_ = 0, fits_ = 0;
  // Hessians of the fit subset's log likelihood already made at a point: a converged Newton
  // search's last stencil and parameter_covariance's own. The first-estimate test and the gate ask
  // for the covariance at the search's optimum again; a memo holds while the measurements and the
  // prior (prior_version_, counted by set_prior) are those it was made with. The same values, bit
  // for bit, as making it again.
  struct HessianMemo {
    FieldParams at;
    int m, prior_version;
    Eigen::Matrix3d hess;
  };
  std::vector<HessianMemo> hessians_;
  // The fit subsets' axis propagators and binary powers (axis_powers.hpp), kept across problems.
  mutable AxisPowersCache powers_;
  int prior_version_ = 0, hessians_reused_ = 0;
  const Eigen::Matrix3d* memo_hessian(const FieldParams& at) const;
  void remember_hessian(const LocalQuadratic& q);
};

}  // namespace adfield
