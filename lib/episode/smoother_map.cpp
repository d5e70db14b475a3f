#include "episode/smoother_map.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/errors.hpp"

namespace adfield {

namespace {
/// The marginal estimator searches theta in (0, theta_max] and |v| <= v_max, the gate's own bounds.
/// An optimum within this fraction of either bound is the search stopped by the wall of its box,
/// not an estimate (issue 19: theta 19.97 of 20 accepted, |v| 4.9 of 5), and is refused.
constexpr double kBoundMargin = 0.02;

bool on_search_bound(WindowEstimate& e, const EstimatorParams& p) {
  if (e.theta >= (1.0 - kBoundMargin) * p.theta_max) {
    e.reason = "theta " + fmt_num(e.theta) + " on the search bound " + fmt_num(p.theta_max);
    return true;
  }
  if (e.v.norm() >= (1.0 - kBoundMargin) * p.v_max) {
    e.reason = "|v| " + fmt_num(e.v.norm()) + " on the search bound " + fmt_num(p.v_max);
    return true;
  }
  return false;
}
}  // namespace

SmootherMap::SmootherMap(const FieldSeries& field, const EpisodeParams& p, const FieldParams& start, int steps)
    : p_(p),
      sm_(field.grid, field.ts, p.sigma, p.smoother),
      solver_(field.grid, start, field.ts),
      zhat_(Frame::Zero(field.grid.rows, field.grid.cols)) {
  sm_.set_field_params(start);
  sm_.reserve(4 * (steps + 1));
}

void SmootherMap::measure(int k, const std::array<Vec2, 4>& positions, const std::array<double, 4>& meas) {
  // A localised position a little off the grid (high fidelity, a robot on the edge) is read at
  // the edge, as the sensor does.
  std::vector<Vec2> pos;
  for (const Vec2& q : positions)
    pos.emplace_back(std::clamp(q.x(), 0.0, solver_.grid().rows - 1.0),
                     std::clamp(q.y(), 0.0, solver_.grid().cols - 1.0));
  sm_.add(k, pos, std::vector<double>(meas.begin(), meas.end()));
}

const Frame& SmootherMap::update(int k, bool rerun, const FieldParams& params, bool last, EpisodeRecord& rec,
                                 bool force) {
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
    const SmootherPrior& pr = sm_.prior();
    rec.prior_fits.push_back({k, pr.length, pr.amplitude, pr.model_sd, lml, m, pr.memory});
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

void SmootherMap::estimate(int k, const FieldParams& start, const FieldParams& in_use,
                           std::vector<WindowEstimate>& out) {
  if (p_.marginal_every == 0 || sm_.measurements() < 100 ||
      (last_marginal_ >= 0 && k - last_marginal_ < p_.marginal_every))
    return;
  last_marginal_ = k;
  // From the last accepted marginal estimate, a smaller first simplex.
  const Smoother::ParamFit fit =
      sm_.fit_field_params(start, p_.estimators.theta_max, p_.estimators.v_max, 120, accepted_ ? 0.33 : 1.0);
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
  else if (within_bounds(e, p_.estimators) && !on_search_bound(e, p_.estimators)) {
    if (!p_.marginal_gate) {
      e.accepted = true;
    } else {
      const double gain = fit.lml * fit.measurements - sm_.subset_log_likelihood(in_use);
      gate_.judge(e, gain, [&](const FieldParams& fp) {
        const Eigen::Matrix3d cov = sm_.parameter_covariance(fp);
        return Eigen::Vector3d(cov.diagonal().cwiseSqrt());
      });
    }
  }
  accepted_ = accepted_ || e.accepted;
  out.push_back(e);
}

Frame SmootherMap::uncertainty(int k, Eigen::Vector3d* param_sd) {
  Frame var = sm_.variance(k);
  Eigen::Vector3d psd = Eigen::Vector3d::Constant(NAN);
  if (p_.param_uncertainty && !p_.known_params && sm_.measurements() >= 100) {
    const Eigen::Matrix3d cov = p_.param_sd_scale * p_.param_sd_scale * sm_.parameter_covariance(sm_.field_params());
    var += sm_.parameter_variance(k, sm_.field_params(), cov);
    psd = cov.diagonal().cwiseSqrt();
  }
  if (param_sd) *param_sd = psd;
  return var.sqrt();
}

void SmootherMap::times(EpisodeRecord& rec) const {
  rec.seconds_smoother_factor = sm_.seconds_factor;
  rec.seconds_smoother_mean = sm_.seconds_mean;
  rec.seconds_smoother_variance = sm_.seconds_variance;
  rec.seconds_smoother_fit = sm_.seconds_fit;
  rec.seconds_smoother_marginal = sm_.seconds_marginal;
}

}  // namespace adfield
