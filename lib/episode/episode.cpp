#include "episode/episode.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "common/errors.hpp"
#include "common/clock.hpp"

namespace adfield {

void EpisodeParams::validate(const char* where) const {
  formation.validate(where);
  filter.validate(where);
  require_finite_nonnegative(where, "sigma", sigma);
  identifier.validate(where);
  if (identify_after < 1) throw ParameterError(std::string(where) + ": identify_after must be >= 1");
  if (refine_every < 1) throw ParameterError(std::string(where) + ": refine_every must be >= 1");
  if (save_every < 0) throw ParameterError(std::string(where) + ": save_every must be >= 0");
  estimators.validate(where);
  if (schedule.every < 1 || schedule.window < 2)
    throw ParameterError(std::string(where) + ": identification schedule needs every >= 1 and window >= 2");
  require_finite_nonnegative(where, "rerun_dv", rerun_dv);
  require_finite_nonnegative(where, "rerun_dtheta", rerun_dtheta);
  smoother.validate(where);
  if (smoother_every < 1) throw ParameterError(std::string(where) + ": smoother_every must be >= 1");
  if (marginal_every < 0) throw ParameterError(std::string(where) + ": marginal_every must be >= 0");
  if ((v_estimator == Method::marginal || theta_estimator == Method::marginal) &&
      (recon != ReconMethod::smoother || marginal_every == 0))
    throw ParameterError(std::string(where) + ": the marginal estimator needs the smoother (--recon smoother) and marginal_every >= 1");
  if (uncertainty_every < 1) throw ParameterError(std::string(where) + ": uncertainty_every must be >= 1");
}

const char* recon_method_name(ReconMethod m) { return m == ReconMethod::smoother ? "smoother" : "insert"; }

ReconMethod parse_recon_method(const std::string& what, const std::string& name) {
  if (name == "insert") return ReconMethod::insert;
  if (name == "smoother") return ReconMethod::smoother;
  throw UsageError(what + ": unknown reconstruction '" + name + "' (insert, smoother)");
}

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t x = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::vector<Cell> random_starts(const Grid& grid, const FormationParams& f, int n, std::uint64_t seed) {
  const int h = f.h_cells;
  if (grid.rows < 2 * h + 1 || grid.cols < 2 * h + 1)
    throw ParameterError("--h: the formation (" + std::to_string(2 * h + 1) + " cells wide) does not fit the " +
                         std::to_string(grid.rows) + "x" + std::to_string(grid.cols) + " grid");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> row(h, grid.rows - 1 - h), col(h, grid.cols - 1 - h);
  std::vector<Cell> out;
  for (int i = 0; i < n; ++i) {
    const int r = row(rng);
    out.push_back(Cell{r, col(rng)});
  }
  return out;
}

void check_start(const Grid& g, const FormationParams& f, Cell start, const std::string& what) {
  if (formation_inside(g, f, start)) return;
  const int h = f.h_cells;
  throw ParameterError(what + ": outside the domain or closer than h = " + std::to_string(h) +
                       " cells to the edge (valid rows " + std::to_string(h) + ".." + std::to_string(g.rows - 1 - h) +
                       ", cols " + std::to_string(h) + ".." + std::to_string(g.cols - 1 - h) + ")");
}

namespace {

/// The estimates of one refresh: the window estimators over the planner's window.
void identify_window(const Track& track, int k0, int k, const FieldSeries& field, const EpisodeParams& p,
                     std::vector<WindowEstimate>& estimates) {
  const double ts = field.ts, dx = field.grid.dx;
  double guess_theta = NAN;
  Vec2 guess_v = Vec2::Constant(NAN);
  for (const auto& e : estimates)
    if (e.method == Method::spacetime && e.accepted) guess_theta = e.theta, guess_v = e.v;
  estimates.push_back(estimate_eq21(track, k0, k, ts, p.estimators));
  const WindowEstimate peak = estimate_peak(track, k0, k, ts, p.estimators);
  estimates.push_back(peak);
  // The spacetime search starts from the peak estimate when it passed its gate, else from the
  // last accepted spacetime estimate, else from a neutral point (estimate_spacetime).
  if (peak.accepted && peak.has_theta()) guess_theta = peak.theta, guess_v = peak.v;
  estimates.push_back(
      estimate_spacetime(track, k0, k, ts, p.formation, dx, p.sigma, p.estimators, guess_theta, guess_v));
}

/// The RLS estimators at a refresh, as rows of the same table (gated on samples and bounds).
void rls_rows(const Estimates& est, int k, const EpisodeParams& p, std::vector<WindowEstimate>& out) {
  WindowEstimate j;
  j.method = Method::rls_joint;
  j.made_at = j.k1 = k;
  j.theta = est.theta_joint;
  j.v = est.v_joint;
  j.samples = est.samples;
  WindowEstimate s = j;
  s.method = Method::rls_source;
  s.theta = est.theta_source;
  s.v = Vec2::Constant(NAN);
  for (WindowEstimate* e : {&j, &s}) {
    if (e->samples < p.identify_after)
      e->reason = std::to_string(e->samples) + " samples at rest, need " + std::to_string(p.identify_after);
    else if (within_bounds(*e, p.estimators))
      e->accepted = true;
  }
  out.push_back(j);
  out.push_back(s);
}

double rmse(const Eigen::Ref<const Frame>& z, const Frame& zh) {
  return std::sqrt((z - zh).square().sum() / static_cast<double>(z.size()));
}

/// Calibration of the uncertainty over the interior cells (the ring is known to be 0): the share
/// within +-2 sd and the mean negative log predictive density of the true value.
void calibration(const Eigen::Ref<const Frame>& z, const Frame& mu, const Frame& sd, double& cover, double& nlpd) {
  constexpr double kHalfLog2Pi = 0.91893853320467274;
  double inside = 0, nl = 0, n = 0;
  for (Eigen::Index r = 1; r + 1 < z.rows(); ++r)
    for (Eigen::Index c = 1; c + 1 < z.cols(); ++c) {
      const double e = z(r, c) - mu(r, c), s = std::max(sd(r, c), 1e-6);
      if (std::abs(e) <= 2.0 * s) inside += 1;
      nl += kHalfLog2Pi + std::log(s) + 0.5 * (e / s) * (e / s);
      n += 1;
    }
  cover = n > 0 ? inside / n : NAN;
  nlpd = n > 0 ? nl / n : NAN;
}

/// The smoother's map over an episode: measurements added every step, a solve every
/// smoother_every steps, at re-runs, prior fits and uncertainty steps, and the map propagated in
/// between; the prior refitted at re-runs, whenever the measurements have doubled, and at the end.
class SmootherMap {
 public:
  SmootherMap(const FieldSeries& field, const EpisodeParams& p, const FieldParams& start, int steps)
      : p_(p),
        sm_(field.grid, field.ts, p.sigma, p.smoother),
        solver_(field.grid, start, field.ts),
        zhat_(Frame::Zero(field.grid.rows, field.grid.cols)) {
    sm_.set_field_params(start);
    sm_.reserve(4 * (steps + 1));
  }
  void measure(int k, const std::array<Vec2, 4>& positions, const std::array<double, 4>& meas) {
    // A localised position a little off the grid (high fidelity, a robot on the edge) is read at
    // the edge, as the sensor does.
    std::vector<Vec2> pos;
    for (const Vec2& q : positions)
      pos.emplace_back(std::clamp(q.x(), 0.0, solver_.grid().rows - 1.0), std::clamp(q.y(), 0.0, solver_.grid().cols - 1.0));
    sm_.add(k, pos, std::vector<double>(meas.begin(), meas.end()));
  }
  /// The map at step k; last: the final step (solve and fit regardless of the schedule).
  /// force: solve now (a planner asks for the posterior); without a rerun or last step no prior fit.
  const Frame& update(int k, bool rerun, const FieldParams& params, bool last, EpisodeRecord& rec, bool force = false) {
    if (force && solved_at_ == k) return zhat_;
    bool solve = force || k % p_.smoother_every == 0 || last || uncertainty_step(k, last);
    if (rerun) {
      sm_.set_field_params(params);
      solver_ = Solver(solver_.grid(), params, solver_.ts());
      solve = true;
    }
    const int m = sm_.measurements();
    if (!force && p_.smoother.fit && m >= 100 && (rerun || last || m >= 2 * fitted_m_)) {
      const double lml = sm_.fit_prior();
      rec.prior_fits.push_back({k, sm_.prior().length, sm_.prior().amplitude, sm_.prior().model_sd, lml, m});
      fitted_m_ = m;
      solve = true;
    }
    // Between solves the map is propagated by the field's solver (SSP-RK3; the smoother's own
    // propagator is exact in time, the two differ by about 1e-4 of the peak per 100 steps).
    if (solve)
      zhat_ = sm_.mean(k);
    else
      solver_.step(zhat_);
    solved_at_ = solve ? k : -1;
    return zhat_;
  }
  /// The marginal-likelihood estimate of theta, v from every measurement so far (at most every
  /// marginal_every steps, from 100 measurements on), as a row of the estimates table.
  void estimate(int k, const FieldParams& start, std::vector<WindowEstimate>& out) {
    if (p_.marginal_every == 0 || sm_.measurements() < 100 || (last_marginal_ >= 0 && k - last_marginal_ < p_.marginal_every))
      return;
    last_marginal_ = k;
    // From the last accepted marginal estimate, a smaller first simplex.
    const Smoother::ParamFit fit = sm_.fit_field_params(start, p_.estimators.theta_max, p_.estimators.v_max, 120,
                                                        marginal_accepted_ ? 0.33 : 1.0);
    WindowEstimate e;
    e.method = Method::marginal;
    e.made_at = e.k1 = k;
    e.k0 = 0;
    e.theta = fit.params.theta;
    e.v = fit.params.v;
    e.residual = -fit.lml;  // negative log likelihood per measurement
    e.samples = fit.measurements;
    if (!fit.converged)
      e.reason = "no convergence in " + std::to_string(fit.evaluations) + " evaluations";
    else if (within_bounds(e, p_.estimators))
      e.accepted = true;
    marginal_accepted_ = marginal_accepted_ || e.accepted;
    out.push_back(e);
  }
  bool uncertainty_step(int k, bool last) const { return last || k % p_.uncertainty_every == 0; }
  /// The posterior standard deviation at step k (the map must have been solved at k): the map's
  /// variance for the parameters used, plus (param_uncertainty) that of theta, v themselves.
  Frame uncertainty(int k, Eigen::Vector3d* param_sd = nullptr) {
    Frame var = sm_.variance(k);
    Eigen::Vector3d psd = Eigen::Vector3d::Constant(NAN);
    if (p_.param_uncertainty && !p_.known_params && sm_.measurements() >= 100) {
      const Eigen::Matrix3d cov = sm_.parameter_covariance(sm_.field_params());
      var += sm_.parameter_variance(k, sm_.field_params(), cov);
      psd = cov.diagonal().cwiseSqrt();
    }
    if (param_sd) *param_sd = psd;
    return var.sqrt();
  }
  bool solved_at(int k) const { return solved_at_ == k; }
  const Frame& map() const { return zhat_; }
  void times(EpisodeRecord& rec) const {
    rec.seconds_smoother_factor = sm_.seconds_factor;
    rec.seconds_smoother_mean = sm_.seconds_mean;
    rec.seconds_smoother_variance = sm_.seconds_variance;
    rec.seconds_smoother_fit = sm_.seconds_fit;
    rec.seconds_smoother_marginal = sm_.seconds_marginal;
  }

 private:
  const EpisodeParams& p_;
  Smoother sm_;
  Solver solver_;
  Frame zhat_;
  int fitted_m_ = 0, solved_at_ = -1, last_marginal_ = -1;
  bool marginal_accepted_ = false;
};

}  // namespace

EpisodeRecord run_episode(const FieldSeries& field, const EpisodeParams& p, Planner& planner, Cell start,
                          std::uint64_t seed, Mobility* mobility) {
  p.validate("run_episode");
  const Grid& g = field.grid;
  check_start(g, p.formation, start,
              "start (" + std::to_string(start.row) + ", " + std::to_string(start.col) + ")");
  const int T = p.steps < 0 ? field.steps : p.steps;
  if (T > field.steps)
    throw ParameterError("steps " + std::to_string(T) + " exceeds the field file's " + std::to_string(field.steps));

  EpisodeRecord rec;
  rec.planner = planner.name();
  rec.start = start;
  rec.seed = seed;
  Sensor sensor(p.sigma, seed);
  FilterParams fp = p.filter;
  fp.sigma = p.sigma;  // the filter floors R for sigma = 0
  CooperativeKF kf(fp, p.formation, g.dx);
  Reconstruction recon(g, field.ts, p.formation);
  Track track;
  Estimates est;
  est.theta_source = est.theta_joint = p.identifier.theta0;

  GridMobility grid_mobility(p.formation);
  Mobility& mob = mobility ? *mobility : grid_mobility;
  FormationFix fix = mob.place(start);
  Cell centre = start;
  Vec2 last_position = formation_centre(fix.estimate);  // the formation's centre as it believes, cells
  double theta_used = std::clamp(p.identifier.theta0, 0.0, p.identifier.theta_max);
  Vec2 v_used = Vec2::Zero();
  if (p.known_params) {
    theta_used = field.params.theta;
    v_used = field.params.v;
  }
  const bool rls_joint = p.theta_estimator != Method::rls_source;
  rec.recon = recon_method_name(p.recon);
  std::optional<SmootherMap> smap;
  if (p.recon == ReconMethod::smoother) smap.emplace(field, p, FieldParams{theta_used, v_used}, T);
  // e_M, RMSE, the saved frames and (smoother) the uncertainty and its calibration at step k.
  auto record_map = [&](int k, bool last) {
    const auto z = field.frame(k);
    const Frame& zh = smap ? smap->map() : recon.estimate();
    auto t = Clock::now();
    rec.e_map.push_back(mapping_error(z, zh));
    rec.rmse.push_back(rmse(z, zh));
    rec.field_mass.push_back(z.abs().sum());
    rec.seconds_error += since(t);
    if (p.save_every > 0 && (k % p.save_every == 0 || last)) {
      rec.saved_k.push_back(k);
      rec.saved_frames.push_back(zh);
    }
    if (smap && smap->uncertainty_step(k, last) && smap->solved_at(k)) {
      t = Clock::now();
      rec.uncertainty_k.push_back(k);
      Eigen::Vector3d psd;
      rec.uncertainty.push_back(smap->uncertainty(k, &psd));
      rec.param_sd.push_back(psd);
      double cover = NAN, nl = NAN;
      calibration(z, zh, rec.uncertainty.back(), cover, nl);
      rec.coverage2.push_back(cover);
      rec.nlpd.push_back(nl);
      rec.seconds_solver += since(t);
    }
  };
  // The last recorded step again, when the episode ended early (left the domain): the smoother
  // solves there, and the step's map, error and saved frame are replaced.
  auto finish_early = [&](int k) {
    if (!smap || smap->solved_at(k)) return;
    auto t = Clock::now();
    smap->update(k, false, FieldParams{theta_used, v_used}, true, rec);
    rec.seconds_solver += since(t);
    rec.e_map.pop_back();
    rec.rmse.pop_back();
    rec.field_mass.pop_back();
    if (!rec.saved_k.empty() && rec.saved_k.back() == k) rec.saved_k.pop_back(), rec.saved_frames.pop_back();
    record_map(k, true);
  };
  for (int k = 0; k <= T; ++k) {
    const auto z = field.frame(k);
    auto t0 = Clock::now();
    // Sensed where the robots are; everything downstream is fed where they believe they are
    // (the same on the grid).
    const std::array<double, 4> meas = sensor.measure_at(z, fix.truth);
    if (smap) smap->measure(k, fix.estimate, meas);
    const Vec2 position = formation_centre(fix.estimate);
    centre = nearest_cell(position);
    Vec2 delta = Vec2::Zero();
    if (k == 0) {
      kf.init(meas);
    } else {
      delta = (position - last_position) * g.dx;
      kf.predict(delta, field.ts, theta_used, v_used);
      kf.update(meas);
    }
    last_position = position;
    if (fix.poses) rec.robot_poses.push_back(*fix.poses);
    track.push(position * g.dx, delta, meas, FilterSnapshot{kf.value(), kf.gradient(), kf.hessian()});
    // The RLS estimators are refreshed every refine_every steps from the whole history
    // (fixed-point passes over the filter, identifier.hpp).
    const size_t before = rec.estimates.size();
    if (k > p.identifier.warmup && (k % p.refine_every == 0 || k == T)) {
      est = identify_history(track, fp, p.formation, g.dx, field.ts, p.identifier, theta_used, v_used,
                             p.identify_after, rls_joint);
      rls_rows(est, k, p, rec.estimates);
    }
    rec.seconds_filter += since(t0);
    // The window estimators run when the planner offers a window (its identification phase, or
    // the schedule for planners without one).
    t0 = Clock::now();
    const int k0 = planner.identify_window(k, p.schedule);
    if (k0 >= 0 && k0 < k) {
      identify_window(track, k0, k, field, p, rec.estimates);
      // The marginal likelihood starts from what the map uses once v is identified, else from
      // this window's spacetime estimate when it passed its gate.
      if (smap) {
        FieldParams start{theta_used, v_used};
        if (rec.identified_at < 0)
          for (const auto& e : rec.estimates)
            if (e.method == Method::spacetime && e.accepted) start = FieldParams{e.theta, e.v};
        smap->estimate(k, start, rec.estimates);
      }
    }
    bool rerun = false;
    if (rec.estimates.size() > before) {
      const Combined cv = combine_final(rec.estimates, p.v_estimator), ct = combine_final(rec.estimates, p.theta_estimator);
      const bool first = cv.has_v && rec.identified_at < 0;
      if (first) rec.identified_at = k;
      if (!p.known_params) {
        const double theta_new = ct.has_theta ? std::clamp(ct.theta, 0.0, p.identifier.theta_max) : theta_used;
        const Vec2 v_new = cv.has_v ? cv.v : v_used;
        // Re-run from k = 0 at the first identification and whenever the parameters move materially.
        rerun = first || (v_new - v_used).norm() > p.rerun_dv ||
                std::abs(theta_new - theta_used) > p.rerun_dtheta * std::max(theta_used, 1e-9);
        theta_used = theta_new;
        v_used = v_new;
      }
    }
    rec.seconds_identify += since(t0);

    t0 = Clock::now();
    if (rerun) rec.reruns.push_back(k);
    if (smap) {
      smap->update(k, rerun, FieldParams{theta_used, v_used}, k == T, rec);
    } else {
      const Frame patch = p.view_scope == ViewScopeMode::oracle ? view_scope_oracle(z, p.formation, centre)
                                                                : view_scope_estimate(kf, p.formation, g.dx);
      recon.advance(k, theta_used, v_used, centre, patch);
      if (rerun) recon.rerun(theta_used, v_used);  // item 6: replay from k = 0 with the new estimates
    }
    rec.seconds_solver += since(t0);
    record_map(k, k == T);

    rec.reward.push_back(k == 0 ? 0.0 : p.reward_a * view_sum(z, p.formation, centre));
    rec.centre.push_back(centre);
    rec.measurements.push_back(meas);
    rec.filter_state.push_back(kf.state());
    rec.filter_var.push_back(kf.covariance().diagonal());
    rec.theta_source.push_back(est.theta_source);
    rec.theta_joint.push_back(est.theta_joint);
    rec.theta_used.push_back(theta_used);
    rec.v_joint.push_back(est.v_joint);
    rec.v_used.push_back(v_used);

    if (k == T) {
      rec.action.push_back(-1);
      rec.mode.push_back(-1);
      rec.end_reason = "t_max";
      rec.reward.back() += p.r_max;
      break;
    }
    t0 = Clock::now();
    // The posterior for planners that plan on the uncertainty: the smoother solved at k.
    const PosteriorFn posterior = [&](Frame& mean, Frame& sd) {
      if (!smap) return false;
      smap->update(k, false, FieldParams{theta_used, v_used}, false, rec, true);
      mean = smap->map();
      sd = smap->uncertainty(k);
      return true;
    };
    const int a = planner.act(PlannerInput{k, centre, kf, g, p.formation, &posterior});
    rec.seconds_planner += since(t0);
    rec.action.push_back(a);
    rec.mode.push_back(static_cast<int>(planner.mode()));
    const Cell d = action_delta(a);
    const Cell next{centre.row + d.row, centre.col + d.col};
    if (!formation_inside(g, p.formation, next)) {
      rec.end_reason = "left_domain";
      rec.reward.back() -= p.r_max;
      finish_early(k);
      break;
    }
    if (!mob.blocked(next).empty()) {
      rec.end_reason = "wall";
      rec.reward.back() -= p.r_max;
      finish_early(k);
      break;
    }
    fix = mob.move(next);
  }
  rec.final_frame = smap ? smap->map() : recon.estimate();
  if (smap) smap->times(rec);
  if (const PlannerLog* log = planner.log()) rec.planner_log = *log;
  for (double r : rec.reward) rec.episode_return += r;
  return rec;
}

}  // namespace adfield
