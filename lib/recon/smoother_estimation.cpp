// The smoother's estimation of its own parameters: the marginal likelihood, the fit subset's
// likelihood of θ, v and its Nelder-Mead fit, their Laplace covariance and its delta-method
// variance, and the prior's fit.
#include <algorithm>
#include <cmath>
#include <limits>

#include "common/clock.hpp"
#include "recon/param_uncertainty.hpp"
#include "recon/prior_fit.hpp"
#include "recon/smoother.hpp"

namespace adfield {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;
}  // namespace

double Smoother::log_marginal_likelihood() {
  solve();
  const int m = measurements();
  return -0.5 * b_.squaredNorm() - 0.5 * logdet_ - 0.5 * m * kLog2Pi;
}

double Smoother::log_likelihood_empty() const {
  const int m = measurements();
  if (m == 0) return 0.0;
  if (!(sigma_ > 0)) return max_abs_y_ == 0 ? 0.0 : -std::numeric_limits<double>::infinity();
  double ss = 0;
  for (const Measurement& x : meas_) ss += x.y * x.y;
  return -0.5 * ss / (sigma_ * sigma_) - m * std::log(sigma_) - 0.5 * m * kLog2Pi;
}

bool Smoother::favours_empty() { return measurements() > 0 && log_marginal_likelihood() < log_likelihood_empty(); }

FitSubset Smoother::fit_subset(int max_measurements) const {
  return make_fit_subset(meas_, row_f_, col_f_, max_measurements);
}

SubsetProblem Smoother::subset_problem(const FitSubset& s, bool memory) const {
  return SubsetProblem(grid_, ts_, s, kernel_factor_of(true), kernel_factor_of(false),
                       prior_.amplitude * prior_.amplitude, noise_var(), memory ? prior_.memory : 0.0, &powers_);
}

const Eigen::Matrix3d* Smoother::memo_hessian(const FieldParams& at) const {
  for (const HessianMemo& h : hessians_)
    if (h.at.theta == at.theta && h.at.v == at.v && h.m == measurements() && h.prior_version == prior_version_)
      return &h.hess;
  return nullptr;
}

void Smoother::remember_hessian(const LocalQuadratic& q) {
  if (!std::isfinite(q.at.theta)) return;
  // Memos of fewer measurements or another prior are stale: at most a few current ones are kept.
  hessians_.erase(
      std::remove_if(hessians_.begin(), hessians_.end(),
                     [&](const HessianMemo& h) { return h.m != measurements() || h.prior_version != prior_version_; }),
      hessians_.end());
  if (hessians_.size() >= 4) hessians_.erase(hessians_.begin());
  hessians_.push_back(HessianMemo{q.at, measurements(), prior_version_, q.hess});
}

Eigen::Matrix3d Smoother::parameter_covariance(const FieldParams& p) {
  const auto t0 = Clock::now();
  if (const Eigen::Matrix3d* h = memo_hessian(p)) {
    ++hessians_reused_;
    seconds_variance += since(t0);
    return laplace_covariance(*h, p);
  }
  compute_vectors();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  SubsetProblem prob = subset_problem(sub, false);
  const LocalQuadratic q = local_quadratic([&](const FieldParams& fp) { return prob.eval_reusing(fp); }, p);
  remember_hessian(q);
  seconds_variance += since(t0);
  return laplace_covariance(q.hess, p);
}

int Smoother::best_start(const std::vector<FieldParams>& candidates, double theta_max, double v_max) {
  if (candidates.size() < 2 || measurements() == 0) return 0;
  const std::vector<double> value = subset_log_likelihoods(candidates, theta_max, v_max);
  int best = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < candidates.size(); ++i)
    if (value[i] > best_value) best_value = value[i], best = static_cast<int>(i);
  return best;
}

std::vector<double> Smoother::subset_log_likelihoods(const std::vector<FieldParams>& candidates, double theta_max,
                                                     double v_max) {
  std::vector<double> value(candidates.size(), -std::numeric_limits<double>::infinity());
  if (measurements() == 0) return value;
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  // The grid's candidates share theta and one component of v in pairs: eval_reusing computes each
  // axis's part once (the same values, bit for bit).
  SubsetProblem prob = subset_problem(sub, false);
  for (size_t i = 0; i < candidates.size(); ++i) {
    const FieldParams& c = candidates[i];
    if (c.theta > 0 && c.theta <= theta_max && c.v.norm() <= v_max) value[i] = prob.eval_reusing(c);
  }
  seconds_marginal += since(t0);
  return value;
}

double Smoother::subset_log_likelihood(const FieldParams& p) {
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  const double lml = subset_problem(sub, false).eval(p);
  seconds_marginal += since(t0);
  return lml;
}

Frame Smoother::parameter_variance(int k, const FieldParams& p, const Eigen::Matrix3d& cov) {
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  const SubsetProblem prob = subset_problem(sub, true);
  const Frame var = delta_method_variance([&](const FieldParams& fp, Frame* mean) { return prob.eval(fp, k, mean); }, p,
                                          cov, grid_.rows, grid_.cols);
  seconds_variance += since(t0);
  return var;
}

Smoother::ParamFit Smoother::fit_field_params(const FieldParams& start, double theta_max, double v_max,
                                              int max_evaluations, double simplex_scale) {
  if (measurements() == 0) {
    ParamFit out;
    out.params = start;
    return out;
  }
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  const SubsetProblem prob = subset_problem(sub, false);
  const ParamFit out = adfield::fit_field_params([&](const FieldParams& fp) { return prob.eval(fp); }, sub.size(),
                                                 start, theta_max, v_max, max_evaluations, simplex_scale);
  seconds_marginal += since(t0);
  return out;
}

Smoother::ParamFit Smoother::newton_field_params(const FieldParams& start, double theta_max, double v_max,
                                                 int max_steps) {
  if (measurements() == 0) {
    ParamFit out;
    out.params = start;
    return out;
  }
  return newton_on_subset(p_.fit_max_measurements, start, theta_max, v_max, max_steps);
}

Smoother::ParamFit Smoother::newton_on_subset(int max_measurements, const FieldParams& start, double theta_max,
                                              double v_max, int max_steps) {
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset(max_measurements);
  SubsetProblem prob = subset_problem(sub, false);
  const ParamFit out = newton_polish([&](const FieldParams& fp) { return prob.eval_reusing(fp); }, sub.size(), start,
                                     theta_max, v_max, max_steps, max_steps > 1 && p_.newton_saddle_free);
  // Only the fit subset's: parameter_covariance asks for no other (the polish's is not read).
  if (max_measurements == p_.fit_max_measurements) remember_hessian(out.last);
  seconds_marginal += since(t0);
  return out;
}

Smoother::ParamFit Smoother::polish_field_params(const FieldParams& p, double theta_max, double v_max,
                                                 bool final_step) {
  ParamFit out;
  out.params = p;
  const int m = measurements();
  const int pm = p_.polish_max_measurements > 0 && final_step && p_.final_polish_max_measurements > 0
                     ? p_.final_polish_max_measurements
                     : p_.polish_max_measurements;
  if (pm <= 0 || m == 0) return out;
  // The larger subset is a different one only when its stride is smaller.
  if (subset_stride(m, pm) >= subset_stride(m, p_.fit_max_measurements)) return out;
  // One step: from the fit's optimum (within about a standard error of the polish subset's) a
  // second moved v by less than 0.005 on the tune suite and cost 10 more evaluations (docs/recon.md).
  // Before the last step, where the fit subset's Hessian at p is at hand (a converged search's,
  // or the covariance's), that Hessian scaled by the subsets' sizes serves for the polish's, its
  // step's length corrected along it: 5-6 evaluations, not 11 (the two subsets' Hessian diagonals
  // are 0.7-1.0 times their sizes' ratio apart on field-1's episodes). The last step's estimate,
  // which the final map uses, keeps its own stencil: with the scaled one there too the
  // lawnmower's final v was farther off in 37 of 60 episodes (docs/recon.md).
  const Eigen::Matrix3d* fit_hess = p_.polish_scaled_hessian && !final_step ? memo_hessian(p) : nullptr;
  if (!fit_hess) return newton_on_subset(pm, p, theta_max, v_max, 1);
  const auto t0 = Clock::now();
  const FitSubset sub = fit_subset(pm);
  const double scale = double(sub.size()) / double(fit_subset(p_.fit_max_measurements).size());
  SubsetProblem prob = subset_problem(sub, false);
  out = newton_step_with_hessian([&](const FieldParams& fp) { return prob.eval_reusing(fp); }, sub.size(), p,
                                 scale * *fit_hess, theta_max, v_max);
  seconds_marginal += since(t0);
  return out;
}

double Smoother::fit_prior() {
  const int m = measurements();
  if (m == 0) return NAN;
  const auto t0 = Clock::now();
  compute_vectors();
  const FitSubset sub = fit_subset(p_.fit_max_measurements);
  SmootherParams bounds = p_;
  if (p_.amplitude_data_max > 0)
    bounds.amplitude_max = std::clamp(p_.amplitude_data_max * max_abs_y_, p_.amplitude_min, p_.amplitude_max);
  const PriorSearch fit = adfield::fit_prior(sub, U_.buf, W_.buf, sigma_, bounds, prior_, fits_ == 0);
  fit_evals_ += fit.evaluations;
  ++fits_;
  // A prior that moved by less than fit_tolerance is kept (no refactorisation).
  const SmootherPrior& next = fit.prior;
  const double tol = p_.fit_tolerance;
  auto moved = [tol](double a, double b) { return std::abs(a / b - 1.0) > tol; };
  // A memory that changes between never (0) and a finite one has moved.
  const bool memory_moved =
      (next.memory > 0) != (prior_.memory > 0) || (next.memory > 0 && moved(next.memory, prior_.memory));
  if (moved(next.length, prior_.length) || moved(next.col_length(), prior_.col_length()) ||
      moved(next.amplitude, prior_.amplitude) ||
      (p_.fit_model_error && (prior_.model_sd <= 0 || moved(next.model_sd, prior_.model_sd))) ||
      (p_.fit_memory && memory_moved))
    set_prior(next);
  seconds_fit += since(t0);
  return fit.lml;
}

}  // namespace adfield
