// The episode loop (episode.hpp's run_episode), a stage a method: sense, filter, identify,
// reconstruct, record, plan, move.
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "common/clock.hpp"
#include "common/errors.hpp"
#include "episode/episode.hpp"
#include "episode/map_scores.hpp"
#include "episode/smoother_map.hpp"
#include "episode/window_rows.hpp"

namespace adfield {

namespace {

/// One episode, a step at a time: each stage of a decision step is one method, called by
/// run() in the order of the loop: sense, filter, identify, reconstruct, record, plan, move.
class EpisodeLoop {
 public:
  EpisodeLoop(const FieldSeries& field, const EpisodeParams& p, Planner& planner, Cell start, std::uint64_t seed,
              Mobility* mobility, int steps)
      : field_(field),
        p_(p),
        planner_(planner),
        g_(field.grid),
        T_(steps),
        sensor_(p.sigma, seed),
        fp_(filter_params(p)),
        kf_(fp_, p.formation, g_.dx),
        recon_(g_, field.ts, p.formation),
        grid_mobility_(p.formation),
        mob_(mobility ? *mobility : grid_mobility_) {
    rec_.planner = planner.name();
    rec_.start = start;
    rec_.seed = seed;
    est_.theta_source = est_.theta_joint = p.identifier.theta0;
    fix_ = mob_.place(start);
    centre_ = start;
    last_position_ = formation_centre(fix_.estimate);
    theta_used_ = std::clamp(p.identifier.theta0, 0.0, p.identifier.theta_max);
    if (p.known_params) {
      theta_used_ = field.params.theta;
      v_used_ = field.params.v;
    }
    rec_.recon = recon_method_name(p.recon);
    if (p.recon == ReconMethod::smoother) smap_.emplace(field, p, FieldParams{theta_used_, v_used_}, T_);
  }

  EpisodeRecord run() {
    for (int k = 0; k <= T_; ++k) {
      const auto z = field_.frame(k);
      const std::array<double, 4> meas = sense(k, z);
      filter(k, meas);
      const bool rerun = identify(k);
      reconstruct(k, z, rerun);
      record(k, z, meas);
      if (k == T_) {
        end(k, "t_max", +p_.r_max);
        break;
      }
      if (!move(k, plan(k))) break;
    }
    return finish();
  }

 private:
  static FilterParams filter_params(const EpisodeParams& p) {
    FilterParams fp = p.filter;
    fp.sigma = p.sigma;  // the filter floors R for sigma = 0
    return fp;
  }

  /// Sensed where the robots are; everything downstream is fed where they believe they are (the
  /// same on the grid).
  std::array<double, 4> sense(int k, const Eigen::Map<const Frame>& z) {
    t0_ = Clock::now();
    const std::array<double, 4> meas = sensor_.measure_at(z, fix_.truth);
    if (smap_) smap_->measure(k, fix_.estimate, meas);
    return meas;
  }

  /// The cooperative Kalman filter, and the track the estimators read.
  void filter(int k, const std::array<double, 4>& meas) {
    const Vec2 position = formation_centre(fix_.estimate);
    centre_ = nearest_cell(position);
    Vec2 delta = Vec2::Zero();
    if (k == 0) {
      kf_.init(meas);
    } else {
      delta = (position - last_position_) * g_.dx;
      kf_.predict(delta, field_.ts, theta_used_, v_used_);
      kf_.update(meas);
    }
    last_position_ = position;
    if (fix_.poses) rec_.robot_poses.push_back(*fix_.poses);
    track_.push(position * g_.dx, delta, meas, FilterSnapshot{kf_.value(), kf_.gradient(), kf_.hessian()});
  }

  /// The estimators, and the parameters the map and the filter use: the RLS refresh every
  /// refine_every steps (timed with the filter), the window estimators when the planner offers a
  /// window, the marginal estimate; true when the reconstruction must be re-run from k = 0.
  bool identify(int k) {
    // The RLS estimators are refreshed every refine_every steps from the whole history
    // (fixed-point passes over the filter, identifier.hpp).
    const size_t before = rec_.estimates.size();
    if (k > p_.identifier.warmup && (k % p_.refine_every == 0 || k == T_)) {
      est_ = identify_history(track_, fp_, p_.formation, g_.dx, field_.ts, p_.identifier, theta_used_, v_used_,
                              p_.identify_after, p_.theta_estimator != Method::rls_source);
      rls_rows(est_, k, p_, rec_.estimates);
    }
    rec_.seconds_filter += since(t0_);
    // The window estimators run when the planner offers a window (its identification phase, or
    // the schedule for planners without one).
    t0_ = Clock::now();
    const int k0 = planner_.identify_window(k, p_.schedule);
    const bool window = k0 >= 0 && k0 < k, at_end = k == T_ && marginal_due(p_.marginal_at_end);
    if (window) window_estimates(track_, k0, k, field_, p_, rec_.estimates);
    if (smap_ && (window || at_end || marginal_on_schedule(k)))
      smap_->estimate(k, marginal_start(), FieldParams{theta_used_, v_used_}, rec_.estimates, at_end);
    bool rerun = false;
    if (rec_.estimates.size() > before) {
      const Combined cv = combine_final(rec_.estimates, p_.v_estimator);
      const Combined ct = combine_final(rec_.estimates, p_.theta_estimator);
      const bool first = cv.has_v && !v_identified();
      if (first) rec_.identified_at = k;
      if (!p_.known_params) {
        const double theta_new = ct.has_theta ? std::clamp(ct.theta, 0.0, p_.identifier.theta_max) : theta_used_;
        const Vec2 v_new = cv.has_v ? cv.v : v_used_;
        // Re-run from k = 0 at the first identification and whenever the parameters move materially.
        rerun = first || (v_new - v_used_).norm() > p_.rerun.dv ||
                std::abs(theta_new - theta_used_) > p_.rerun.dtheta * std::max(theta_used_, 1e-9);
        theta_used_ = theta_new;
        v_used_ = v_new;
      }
    }
    rec_.seconds_identify += since(t0_);
    return rerun;
  }

  bool v_identified() const { return rec_.identified_at >= 0; }

  /// Whether a marginal estimate outside the planner's windows (on the schedule's steps, at the last
  /// step) is wanted now by its setting: always, while v is unidentified, or never.
  bool marginal_due(MarginalSchedule when) const {
    return when == MarginalSchedule::always || (when == MarginalSchedule::unidentified && !v_identified());
  }

  /// The marginal likelihood starts from what the map uses once v is identified, else from the
  /// last spacetime estimate that passed its gate.
  FieldParams marginal_start() const {
    FieldParams start{theta_used_, v_used_};
    if (!v_identified())
      for (const auto& e : rec_.estimates)
        if (e.method == Method::spacetime && e.accepted) start = FieldParams{e.theta, e.v};
    return start;
  }

  /// Whether the marginal estimator runs at k without a window from the planner: on the
  /// schedule's steps, while v is unidentified or always (EpisodeParams::marginal_schedule), but
  /// not while the planner is in its identification phase: its window is due, and a fit just
  /// before it would hold the window's fit off by --marginal-every (measured: field-3's dqn
  /// identified at k = 75 instead of 79-106 and ended at 0.074 instead of 0.059).
  bool marginal_on_schedule(int k) const {
    if (!marginal_due(p_.marginal_schedule) || planner_.mode() == Mode::identify) return false;
    return k + 1 >= p_.schedule.window && k % p_.schedule.every == 0;
  }

  /// The map at k: the smoother's, or the source's insert (its view scope written, then
  /// propagated; replayed from k = 0 on a re-run).
  void reconstruct(int k, const Eigen::Map<const Frame>& z, bool rerun) {
    t0_ = Clock::now();
    if (rerun) rec_.reruns.push_back(k);
    if (smap_) {
      smap_->update(k, rerun, FieldParams{theta_used_, v_used_}, k == T_, rec_);
    } else {
      const Frame patch = p_.view_scope == ViewScopeMode::oracle ? view_scope_oracle(z, p_.formation, centre_)
                                                                 : view_scope_estimate(kf_, p_.formation, g_.dx);
      recon_.advance(k, theta_used_, v_used_, centre_, patch);
      if (rerun) recon_.rerun(theta_used_, v_used_);  // item 6: replay from k = 0 with the new estimates
    }
    rec_.seconds_solver += since(t0_);
  }

  /// The step's rows of the record: the map's error and frames, then the state.
  void record(int k, const Eigen::Map<const Frame>& z, const std::array<double, 4>& meas) {
    record_map(k, k == T_);
    rec_.reward.push_back(k == 0 ? 0.0 : p_.reward_a * view_sum(z, p_.formation, centre_));
    rec_.centre.push_back(centre_);
    rec_.measurements.push_back(meas);
    rec_.filter_state.push_back(kf_.state());
    rec_.filter_var.push_back(kf_.covariance().diagonal());
    rec_.theta_source.push_back(est_.theta_source);
    rec_.theta_joint.push_back(est_.theta_joint);
    rec_.theta_used.push_back(theta_used_);
    rec_.v_joint.push_back(est_.v_joint);
    rec_.v_used.push_back(v_used_);
  }

  /// e_M, RMSE, the saved frames and (smoother) the uncertainty and its calibration at step k.
  void record_map(int k, bool last) {
    const auto z = field_.frame(k);
    const Frame& zh = smap_ ? smap_->map() : recon_.estimate();
    auto t = Clock::now();
    rec_.e_map.push_back(mapping_error(z, zh));
    rec_.rmse.push_back(map_rmse(z, zh));
    rec_.field_mass.push_back(z.abs().sum());
    rec_.seconds_error += since(t);
    if (p_.save_every > 0 && (k % p_.save_every == 0 || last)) {
      rec_.saved_k.push_back(k);
      rec_.saved_frames.push_back(zh);
    }
    if (smap_ && smap_->uncertainty_step(k, last) && smap_->solved_at(k)) {
      t = Clock::now();
      rec_.uncertainty_k.push_back(k);
      Eigen::Vector3d psd;
      rec_.uncertainty.push_back(smap_->uncertainty(k, v_identified(), &psd));
      rec_.param_sd.push_back(psd);
      std::array<double, 3> cover{};
      double nl = NAN;
      // The Gaussian predictive's own calibration: for z > 0 its +-q sd interval holds z exactly
      // when the interval of max(Z, 0), whose median the reported map is, does.
      map_calibration(z, smap_->predictive_mean(), rec_.uncertainty.back(), cover, nl);
      rec_.coverage1.push_back(cover[0]);
      rec_.coverage2.push_back(cover[1]);
      rec_.coverage3.push_back(cover[2]);
      rec_.nlpd.push_back(nl);
      rec_.seconds_solver += since(t);
    }
  }

  /// The planner's action at k, with the smoother's posterior for planners that plan on the
  /// uncertainty (solved at k when asked).
  int plan(int k) {
    t0_ = Clock::now();
    const PosteriorFn posterior = [&](Frame& mean, Frame& sd) {
      if (!smap_) return false;
      smap_->update(k, false, FieldParams{theta_used_, v_used_}, false, rec_, true);
      mean = smap_->predictive_mean();
      // The fitted amplitude's sd: the floor calibrates what is reported and leaves paths alone
      // (with it, dqn's destinations moved in 2 of 30 test-field-1 episodes, both for the worse).
      sd = smap_->uncertainty(k, v_identified(), nullptr, false);
      return true;
    };
    const int a = planner_.act(PlannerInput{k, centre_, kf_, g_, p_.formation, &posterior});
    rec_.seconds_planner += since(t0_);
    rec_.action.push_back(a);
    rec_.mode.push_back(static_cast<int>(planner_.mode()));
    return a;
  }

  /// The formation moved by action a; false (the episode ended) when it would leave the domain
  /// or run into a wall.
  bool move(int k, int a) {
    const Cell d = action_delta(a);
    const Cell next{centre_.row + d.row, centre_.col + d.col};
    if (!formation_inside(g_, p_.formation, next)) {
      end(k, "left_domain", -p_.r_max);
      finish_early(k);
      return false;
    }
    if (!mob_.blocked(next).empty()) {
      end(k, "wall", -p_.r_max);
      finish_early(k);
      return false;
    }
    fix_ = mob_.move(next);
    return true;
  }

  /// The end of the episode at k: why, and the terminal reward (+R_max at T_max, -R_max else).
  void end(int k, const char* reason, double reward) {
    if (k == T_) {
      rec_.action.push_back(-1);
      rec_.mode.push_back(-1);
    }
    rec_.end_reason = reason;
    rec_.reward.back() += reward;
  }

  /// The last recorded step again, when the episode ended early (left the domain): the smoother
  /// solves there, and the step's map, error and saved frame are replaced.
  void finish_early(int k) {
    if (!smap_ || smap_->solved_at(k)) return;
    auto t = Clock::now();
    smap_->update(k, false, FieldParams{theta_used_, v_used_}, true, rec_);
    rec_.seconds_solver += since(t);
    rec_.e_map.pop_back();
    rec_.rmse.pop_back();
    rec_.field_mass.pop_back();
    if (!rec_.saved_k.empty() && rec_.saved_k.back() == k) rec_.saved_k.pop_back(), rec_.saved_frames.pop_back();
    record_map(k, true);
  }

  EpisodeRecord finish() {
    rec_.final_frame = smap_ ? smap_->map() : recon_.estimate();
    if (smap_) smap_->times(rec_);
    if (const PlannerLog* log = planner_.log()) rec_.planner_log = *log;
    for (double r : rec_.reward) rec_.episode_return += r;
    return std::move(rec_);
  }

  const FieldSeries& field_;
  const EpisodeParams& p_;
  Planner& planner_;
  const Grid& g_;
  const int T_;
  EpisodeRecord rec_;
  Sensor sensor_;
  FilterParams fp_;
  CooperativeKF kf_;
  Reconstruction recon_;
  Track track_;
  Estimates est_;
  GridMobility grid_mobility_;
  Mobility& mob_;
  std::optional<SmootherMap> smap_;
  FormationFix fix_;
  Cell centre_;
  Vec2 last_position_ = Vec2::Zero();  // the formation's centre as it believes, cells
  double theta_used_ = 0;
  Vec2 v_used_ = Vec2::Zero();
  Clock::time_point t0_;
};

}  // namespace

EpisodeRecord run_episode(const FieldSeries& field, const EpisodeParams& p, Planner& planner, Cell start,
                          std::uint64_t seed, Mobility* mobility) {
  p.validate("run_episode");
  check_start(field.grid, p.formation, start,
              "start (" + std::to_string(start.row) + ", " + std::to_string(start.col) + ")");
  const int T = p.steps < 0 ? field.steps : p.steps;
  if (T > field.steps)
    throw ParameterError("steps " + std::to_string(T) + " exceeds the field file's " + std::to_string(field.steps));
  return EpisodeLoop(field, p, planner, start, seed, mobility, T).run();
}

}  // namespace adfield
