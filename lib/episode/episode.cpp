#include "episode/episode.hpp"

#include <algorithm>
#include <chrono>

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
    throw ParameterError("random_starts: the formation (" + std::to_string(2 * h + 1) + " cells) does not fit the grid");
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
  MeasurementHistory history;
  Estimates est;
  est.theta_source = est.theta_joint = p.identifier.theta0;

  Cell centre = start;
  double theta_used = std::clamp(p.identifier.theta0, 0.0, p.identifier.theta_max);
  Vec2 v_used = Vec2::Zero();
  if (p.known_params) {
    theta_used = field.params.theta;
    v_used = field.params.v;
  }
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
    history.measurements.push_back(meas);
    history.delta.push_back(delta);
    // Identification is refreshed every refine_every steps from the whole history (fixed-point
    // passes over the filter, identifier.hpp); between refreshes the estimates are held.
    bool identified_now = false;
    if (k > p.identifier.warmup && (k % p.refine_every == 0 || k == T)) {
      const bool joint = p.theta_from == ThetaSource::joint;
      est = identify_history(history, fp, p.formation, g.dx, field.ts, p.identifier, theta_used, v_used,
                             p.identify_after, joint);
      if (rec.identified_at < 0 && est.samples >= p.identify_after) {
        rec.identified_at = k;
        identified_now = !p.known_params;
      }
      if (!p.known_params) {
        const double theta_hat = joint ? est.theta_joint : est.theta_source;
        theta_used = std::clamp(theta_hat, 0.0, p.identifier.theta_max);
        if (rec.identified_at >= 0 && joint) v_used = est.v_joint;
      }
    }
    rec.seconds_filter += since(t0);

    t0 = Clock::now();
    const Frame patch = p.view_scope == ViewScopeMode::oracle ? view_scope_oracle(z, p.formation, centre)
                                                              : view_scope_estimate(kf, p.formation, g.dx);
    recon.advance(k, theta_used, v_used, centre, patch);
    if (identified_now) recon.rerun(theta_used, v_used);  // item 6: replay from k = 0 with v_hat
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
      rec.end_reason = "t_max";
      rec.reward.back() += p.r_max;
      break;
    }
    t0 = Clock::now();
    const int a = planner.act(PlannerInput{k, centre, kf, g, p.formation});
    rec.seconds_planner += since(t0);
    rec.action.push_back(a);
    const Cell d = action_delta(a);
    const Cell next{centre.row + d.row, centre.col + d.col};
    if (!formation_inside(g, p.formation, next)) {
      rec.end_reason = "left_domain";
      rec.reward.back() -= p.r_max;
      break;
    }
    centre = next;
  }
  for (double r : rec.reward) rec.episode_return += r;
  return rec;
}

}  // namespace adfield
