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

/// The first marginal estimate accepted must explain the data better than the parameters in use
/// (no drift, before identification) by this many nats: on a field not yet seen any parameters
/// explain the data, and a first estimate accepted there held the later ones in its basin.
constexpr double kFirstMargin = 2.0;
/// ... and its v must be this precise (the map's standard error, length/time): on field-2 and
/// heldout-1 first estimates with 0.1-0.2 were more than 0.1 off in half the cases.
constexpr double kFirstMaxVStd = 0.1;
/// The scale of the Laplace standard deviations the precision rule above and the planners' sd were
/// chosen with (the map's param_sd_scale until it was calibrated apart, docs/recon.md): what they
/// read does not move with the reported sd's calibration.
constexpr double kRuleSdScale = 2.0;
/// ... or confirmed by a candidate at least this many steps older (fits 50 apart, the default,
/// always are; with --marginal-every-first 25 the one just before shares most of its data).
constexpr int kConfirmGap = 50;
// At most this many Newton steps in the marginal estimate's search (search()).
constexpr int kNewtonSteps = 6;
/// A mirror image of the first candidate's v (mirror_search) is searched from when its likelihood
/// is within this many nats of the candidate's optimum: a point a few standard errors off a
/// better mode of its own loses about this much to it.
constexpr double kMirrorWindow = 10.0;
/// ... and is worth trying only this far from the candidate's v (a component near 0 is its own image).
constexpr double kMirrorDistinct = 0.2;

/// Where the marginal estimator may start: the start given and every estimate the other
/// estimators made at this step (theta from the start, or 1, when they give none); before an
/// estimate of its own was accepted (grid) also a coarse grid, theta 0.5 and 1.5 with v = 0 and
/// |v| = 0.6 at eight headings. Before identification the start given is theta 0 (nothing known)
/// or a window's spacetime estimate, and Nelder-Mead from theta ~ 0 ran out of evaluations far
/// from any optimum (docs/recon.md).
std::vector<FieldParams> start_candidates(int k, const FieldParams& start, const std::vector<WindowEstimate>& est,
                                          bool grid) {
  std::vector<FieldParams> c{start};
  const double theta0 = start.theta > 1e-3 ? start.theta : 1.0;
  for (const WindowEstimate& e : est)
    if (e.made_at == k && e.method != Method::marginal && e.has_v() && std::isfinite(e.v.norm()))
      c.push_back(FieldParams{e.has_theta() && e.theta > 0 ? e.theta : theta0, e.v});
  if (!grid) return c;
  for (double theta : {0.5, 1.5}) {
    c.push_back(FieldParams{theta, Vec2::Zero()});
    for (int j = 0; j < 8; ++j) {
      const double a = j * 0.7853981633974483;  // pi / 4
      c.push_back(FieldParams{theta, 0.6 * Vec2(std::cos(a), std::sin(a))});
    }
  }
  return c;
}

/// The estimates table's row for fit, made at step k, not yet judged.
WindowEstimate candidate(int k, const Smoother::ParamFit& fit) {
  WindowEstimate e;
  e.method = Method::marginal;
  e.made_at = e.k1 = k;
  e.k0 = 0;
  e.theta = fit.params.theta;
  e.v = fit.params.v;
  e.residual = -fit.lml;  // negative log likelihood per measurement
  e.samples = fit.measurements;
  return e;
}

/// The fit's log likelihood over its subset (ParamFit's lml is per measurement).
double subset_total(const Smoother::ParamFit& fit) { return fit.lml * fit.measurements; }
}  // namespace

SmootherMap::SmootherMap(const FieldSeries& field, const EpisodeParams& p, const FieldParams& start, int steps)
    : p_(p),
      sm_(field.grid, field.ts, p.sigma, p.smoother),
      solver_(field.grid, start, field.ts),
      zhat_(Frame::Zero(field.grid.rows, field.grid.cols)),
      clipped_(zhat_),
      unidentified_memory_(p.unidentified_memory_steps(field.grid.dx, field.ts)) {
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

bool SmootherMap::prior_fit_due(int m, bool rerun, bool last) const {
  if (!p_.smoother.fit || m < 100) return false;
  if (rerun || last || m >= p_.prior_refit_data_growth * fitted_m_) return true;
  const double g = p_.prior_refit_growth, y = sm_.max_abs_measurement();
  return g > 0 && y >= 5 * p_.sigma && y >= g * fitted_max_abs_y_;
}

const Frame& SmootherMap::update(int k, bool rerun, const FieldParams& params, bool last, EpisodeRecord& rec,
                                 bool force) {
  if (force && solved_at_ == k) return map();
  // Until v is identified the map is made at v = 0 and old measurements fade (the cap lifts at the
  // identification's re-run, which rebuilds the factor anyway).
  sm_.set_map_memory_cap(rec.identified_at >= 0 || p_.known_params ? 0.0 : unidentified_memory_);
  bool solve = force || k % p_.smoother_every == 0 || last || uncertainty_step(k, last);
  if (rerun) {
    sm_.set_field_params(params);
    solver_ = Solver(solver_.grid(), params, solver_.ts());
    solve = true;
  }
  const int m = sm_.measurements();
  if (!force && prior_fit_due(m, rerun, last)) {
    const double lml = sm_.fit_prior();
    const SmootherPrior& pr = sm_.prior();
    rec.prior_fits.push_back({k, pr.length, pr.amplitude, pr.model_sd, lml, m, pr.memory, pr.col_length()});
    fitted_m_ = m;
    fitted_max_abs_y_ = sm_.max_abs_measurement();
    solve = true;
  }
  // Between solves the map is propagated by the field's solver (SSP-RK3; the smoother's own
  // propagator is exact in time, the two differ by about 1e-4 of the peak per 100 steps).
  if (solve) {
    zhat_ = sm_.mean(k);
    // Measurements that no field explains better than the prior does say nothing is there yet:
    // the empty map, not the mean's trace of their noise.
    if (p_.empty_test && sm_.favours_empty()) {
      zhat_.setZero();
      rec.empty_map_k.push_back(k);
    }
  } else {
    solver_.step(zhat_);
  }
  solved_at_ = solve ? k : -1;
  if (p_.nonnegative_map) clipped_ = zhat_.max(0.0);
  return map();
}

void SmootherMap::estimate(int k, const FieldParams& start, const FieldParams& in_use, std::vector<WindowEstimate>& out,
                           bool at_end) {
  int every = !accepted() && p_.marginal_every_first > 0 ? p_.marginal_every_first : p_.marginal_every;
  // The estimate after the first accepted one comes sooner: it confirms or corrects it.
  if (accepted() && last_marginal_ == first_accepted_at_ && p_.marginal_confirm_after > 0)
    every = std::min(every, p_.marginal_confirm_after);
  if (p_.marginal_every == 0 || sm_.measurements() < 100 ||
      (last_marginal_ >= 0 && k - last_marginal_ < every && !at_end))
    return;
  last_marginal_ = k;
  // From the best of several starts (start_candidates); from an accepted marginal estimate with a
  // smaller first simplex.
  FieldParams from = start;
  if (p_.marginal_starts) {
    const std::vector<FieldParams> c = start_candidates(k, start, out, !accepted());
    from = c[static_cast<size_t>(sm_.best_start(c, p_.estimators.theta_max, p_.estimators.v_max))];
  }
  Smoother::ParamFit fit = search(from);
  const bool first = p_.marginal_starts && !accepted();
  WindowEstimate e = candidate(k, fit);
  double gain = NAN;  // the fit's gain on the parameters in use, for the first-acceptance margin and the gate
  bool admitted = admissible(e, fit, in_use, first, gain);
  if (admitted && first && p_.mirror_check) {
    // The first estimate that would be accepted against the optimum searched from its mirror image.
    const Smoother::ParamFit other = mirror_search(fit);
    if (other.params.theta != fit.params.theta || other.params.v != fit.params.v) {
      candidates_.pop_back();  // first_precise's entry for the optimum given way
      fit = other;
      e = candidate(k, fit);
      gain = NAN;
      admitted = admissible(e, fit, in_use, first, gain);
    }
  }
  if (admitted && !p_.marginal_gate) {
    e.accepted = true;
  } else if (admitted) {
    gate_.judge(e, std::isnan(gain) ? gain_over(fit, in_use) : gain, [&](const FieldParams& fp) {
      const Eigen::Matrix3d cov = sm_.parameter_covariance(fp);
      return Eigen::Vector3d(cov.diagonal().cwiseSqrt());
    });
  }
  if (e.accepted) polish(e, at_end);
  if (e.accepted && !accepted()) first_accepted_at_ = k;
  out.push_back(e);
}

bool SmootherMap::admissible(WindowEstimate& e, const Smoother::ParamFit& fit, const FieldParams& in_use, bool first,
                             double& gain) {
  if (!fit.converged) {
    e.reason = "no convergence in " + std::to_string(fit.evaluations) + " evaluations";
    return false;
  }
  if (!within_bounds(e, p_.estimators) || on_search_bound(e, p_.estimators)) return false;  // e.reason says why
  if (!first) return true;
  gain = gain_over(fit, in_use);
  if (gain < kFirstMargin) {
    e.reason = "the first estimate gains " + fmt_num(gain) + " nats on the parameters in use (needs " +
               fmt_num(kFirstMargin) + ")";
    return false;
  }
  return first_precise(e);  // e.reason says why not
}

double SmootherMap::gain_over(const Smoother::ParamFit& fit, const FieldParams& in_use) {
  return subset_total(fit) - sm_.subset_log_likelihood(in_use);
}

Smoother::ParamFit SmootherMap::search(const FieldParams& from) {
  const double theta_max = p_.estimators.theta_max, v_max = p_.estimators.v_max;
  // Newton steps from the best start, whose points share their axes' parts, in a fraction of the
  // simplex's evaluations; the simplex from where they stopped only where they do not converge, a
  // third of the first one's size once an estimate was accepted (docs/recon.md).
  Smoother::ParamFit newton;
  if (p_.marginal_search == MarginalSearch::newton) {
    newton = sm_.newton_field_params(from, theta_max, v_max, kNewtonSteps);
    if (newton.converged) return newton;
  }
  const FieldParams nm_from = newton.evaluations > 0 ? newton.params : from;
  Smoother::ParamFit fit = sm_.fit_field_params(nm_from, theta_max, v_max, 120, accepted() ? 0.33 : 1.0);
  fit.evaluations += newton.evaluations;
  return fit;
}

Smoother::ParamFit SmootherMap::mirror_search(const Smoother::ParamFit& fit) {
  // A plume seen from one side only leaves a local optimum at a drift's mirror image: the
  // saddle-free search (newton_saddle_free) converged there on field-1's start 29 at k = 75, 23
  // nats below the optimum near the truth, and accepted first it held the later estimates in its
  // basin to k = 225 (docs/recon.md). The images are tried at v's own theta (two new axis parts,
  // about one evaluation); a search runs from the most likely where it comes near.
  const double theta_max = p_.estimators.theta_max, v_max = p_.estimators.v_max;
  const FieldParams& p = fit.params;
  std::vector<FieldParams> images;
  for (const Vec2& flip : {Vec2(-1, 1), Vec2(1, -1), Vec2(-1, -1)}) {
    const FieldParams q{p.theta, p.v.cwiseProduct(flip)};
    if ((q.v - p.v).norm() >= kMirrorDistinct) images.push_back(q);
  }
  if (images.empty()) return fit;
  const double f = subset_total(fit);
  const std::vector<double> value = sm_.subset_log_likelihoods(images, theta_max, v_max);
  const size_t best = static_cast<size_t>(std::max_element(value.begin(), value.end()) - value.begin());
  if (!(value[best] >= f - kMirrorWindow)) return fit;
  const Smoother::ParamFit other = search(images[best]);
  return other.converged && subset_total(other) > f ? other : fit;
}

void SmootherMap::polish(WindowEstimate& e, bool final_step) {
  // The search and the gate run on the fit subset (fit_max_measurements); the accepted estimate
  // is then refined on the larger polish subset, which pins v down where every q-th step leaves
  // it 0.05-0.1 off (docs/recon.md); the last step's, which the final map uses, on a larger one
  // still. A polished point outside the bounds is not used.
  const Smoother::ParamFit pol =
      sm_.polish_field_params(FieldParams{e.theta, e.v}, p_.estimators.theta_max, p_.estimators.v_max, final_step);
  if (pol.evaluations == 0) return;
  WindowEstimate polished = e;
  polished.theta = pol.params.theta;
  polished.v = pol.params.v;
  polished.residual = -pol.lml;
  polished.samples = pol.measurements;
  if (!within_bounds(polished, p_.estimators) || on_search_bound(polished, p_.estimators)) return;
  e = polished;
  polished_ = FieldParams{e.theta, e.v};
  polished_samples_ = pol.measurements;
}

Eigen::Matrix3d SmootherMap::parameter_covariance(bool reported) {
  const FieldParams& fp = sm_.field_params();
  const double scale = reported ? p_.param_sd_scale : kRuleSdScale;
  Eigen::Matrix3d cov = scale * scale * sm_.parameter_covariance(fp);
  // The estimate in use was polished on a larger subset than the fit's, whose Hessian this is:
  // its information is that subset's, the fit's curvature times their sizes' ratio (as the
  // polish's own step takes it, Smoother::polish_field_params).
  if (reported && p_.param_sd_polished && polished_samples_ > 0 && fp.theta == polished_.theta && fp.v == polished_.v)
    cov *= std::min(1.0, double(sm_.fit_subset_size()) / double(polished_samples_));
  return cov;
}

bool SmootherMap::first_precise(WindowEstimate& e) {
  // The first accepted estimate must also be precise: v's standard error (the map's, the Laplace
  // one times kRuleSdScale) at most kFirstMaxVStd. A rough early estimate accepted made the
  // lawnmower's map worse than the empty one mid-episode (docs/recon.md).
  const Eigen::Matrix3d cov = sm_.parameter_covariance(FieldParams{e.theta, e.v});
  e.v_std = kRuleSdScale * std::sqrt(std::max(cov(1, 1), cov(2, 2)));
  // ... or confirmed: within 2 of its standard errors of the latest earlier candidate made at least
  // kConfirmGap steps before (refused or not).
  const bool precise = e.v_std <= kFirstMaxVStd;
  bool confirmed = false;
  for (auto c = candidates_.rbegin(); c != candidates_.rend(); ++c)
    if (c->first <= e.made_at - kConfirmGap) {
      confirmed = (e.v - c->second).norm() <= 2.0 * e.v_std;
      break;
    }
  candidates_.emplace_back(e.made_at, e.v);
  if (precise || confirmed) return true;
  e.reason = "the first estimate's standard error of v " + fmt_num(e.v_std) + " above " + fmt_num(kFirstMaxVStd) +
             ", unconfirmed";
  return false;
}

Frame SmootherMap::uncertainty(int k, bool v_identified, Eigen::Vector3d* param_sd, bool reported) {
  Frame var = sm_.variance(k, reported);
  Eigen::Vector3d psd = Eigen::Vector3d::Constant(NAN);
  if (p_.param_uncertainty && !p_.known_params && sm_.measurements() >= 100) {
    Eigen::Matrix3d cov = parameter_covariance(reported);
    // While v is unidentified, an independent sd per component of v on top: every cell's variance
    // grows.
    if (!v_identified) cov.diagonal().tail<2>().array() += p_.unidentified_v_sd * p_.unidentified_v_sd;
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
