#include "episode/episode.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace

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

}  // namespace

EpisodeRecord run_episode(const FieldSeries& field, const EpisodeParams& p, Planner& planner, Cell start,
                          std::uint64_t seed) {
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

  Cell centre = start;
  double theta_used = std::clamp(p.identifier.theta0, 0.0, p.identifier.theta_max);
  Vec2 v_used = Vec2::Zero();
  if (p.known_params) {
    theta_used = field.params.theta;
    v_used = field.params.v;
  }
  const bool rls_joint = p.theta_estimator != Method::rls_source;
  for (int k = 0; k <= T; ++k) {
    const auto z = field.frame(k);
    auto t0 = Clock::now();
    const std::array<double, 4> meas = sensor.measure(z, robot_cells(p.formation, centre));
    Vec2 delta = Vec2::Zero();
    if (k == 0) {
      kf.init(meas);
    } else {
      const Cell last = rec.centre.back();
      delta = Vec2(centre.row - last.row, centre.col - last.col) * g.dx;
      kf.predict(delta, field.ts, theta_used, v_used);
      kf.update(meas);
    }
    track.push(Vec2(centre.row, centre.col) * g.dx, delta, meas, FilterSnapshot{kf.value(), kf.gradient(), kf.hessian()});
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
    if (k0 >= 0 && k0 < k) identify_window(track, k0, k, field, p, rec.estimates);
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
    const Frame patch = p.view_scope == ViewScopeMode::oracle ? view_scope_oracle(z, p.formation, centre)
                                                              : view_scope_estimate(kf, p.formation, g.dx);
    recon.advance(k, theta_used, v_used, centre, patch);
    if (rerun) {
      recon.rerun(theta_used, v_used);  // item 6: replay from k = 0 with the new estimates
      rec.reruns.push_back(k);
    }
    rec.seconds_solver += since(t0);

    t0 = Clock::now();
    rec.e_map.push_back(mapping_error(z, recon.estimate()));
    rec.field_mass.push_back(z.abs().sum());
    rec.seconds_error += since(t0);
    if (p.save_every > 0 && (k % p.save_every == 0 || k == T)) {
      rec.saved_k.push_back(k);
      rec.saved_frames.push_back(recon.estimate());
    }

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
    const int a = planner.act(PlannerInput{k, centre, kf, g, p.formation});
    rec.seconds_planner += since(t0);
    rec.action.push_back(a);
    rec.mode.push_back(static_cast<int>(planner.mode()));
    const Cell d = action_delta(a);
    const Cell next{centre.row + d.row, centre.col + d.col};
    if (!formation_inside(g, p.formation, next)) {
      rec.end_reason = "left_domain";
      rec.reward.back() -= p.r_max;
      break;
    }
    centre = next;
  }
  rec.final_frame = recon.estimate();
  if (const PlannerLog* log = planner.log()) rec.planner_log = *log;
  for (double r : rec.reward) rec.episode_return += r;
  return rec;
}

}  // namespace adfield
