#include "estimation/estimators.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

namespace {
constexpr const char* kMethodNames[kNumMethods] = {"eq21", "peak", "spacetime", "rls-joint", "rls-source", "marginal"};

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const size_t n = x.size();
  return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

/// Least-squares line y = a + b t; returns b, its standard error and the rms residual.
struct Line {
  double slope = 0, slope_std = 0, rms = 0, intercept = 0;
};
Line fit_line(const std::vector<double>& t, const std::vector<double>& y) {
  const double n = static_cast<double>(t.size());
  double mt = 0, my = 0;
  for (size_t i = 0; i < t.size(); ++i) mt += t[i] / n, my += y[i] / n;
  double stt = 0, sty = 0;
  for (size_t i = 0; i < t.size(); ++i) stt += (t[i] - mt) * (t[i] - mt), sty += (t[i] - mt) * (y[i] - my);
  Line l;
  if (stt <= 0) return l;
  l.slope = sty / stt;
  l.intercept = my - l.slope * mt;
  double rss = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    const double r = y[i] - l.intercept - l.slope * t[i];
    rss += r * r;
  }
  l.rms = std::sqrt(rss / n);
  l.slope_std = n > 2 ? std::sqrt(rss / (n - 2) / stt) : INFINITY;
  return l;
}
}  // namespace

void check_window(const Track& t, int k0, int k1, const char* where) {
  if (k0 < 0 || k1 >= t.size() || k1 <= k0)
    throw ParameterError(std::string(where) + ": window [" + std::to_string(k0) + ", " + std::to_string(k1) +
                         "] outside the track of " + std::to_string(t.size()) + " steps");
}

bool within_bounds(WindowEstimate& e, const EstimatorParams& p) {
  if (e.has_v() && !(e.v.norm() <= p.v_max)) {
    e.reason = "|v| " + fmt_num(e.v.norm()) + " above v_max " + fmt_num(p.v_max);
    return false;
  }
  if (e.has_theta() && !(e.theta >= p.theta_min && e.theta <= p.theta_max)) {
    e.reason = "theta " + fmt_num(e.theta) + " outside [" + fmt_num(p.theta_min) + ", " + fmt_num(p.theta_max) + "]";
    return false;
  }
  return true;
}

bool v_std_ok(WindowEstimate& e, const EstimatorParams& p) {
  const double limit = std::max(p.max_v_std, p.max_v_std_rel * e.v.norm());
  if (e.v_std <= limit) return true;
  e.reason = "standard error of v " + fmt_num(e.v_std) + " above " + fmt_num(limit);
  return false;
}

const char* method_name(Method m) { return kMethodNames[static_cast<int>(m)]; }

Method parse_method(const std::string& option, const std::string& name) {
  std::string known;
  for (int i = 0; i < kNumMethods; ++i) {
    if (name == kMethodNames[i]) return static_cast<Method>(i);
    known += (i ? ", " : "") + std::string(kMethodNames[i]);
  }
  throw UsageError(option + ": unknown estimator '" + name + "' (known: " + known + ")");
}

std::string method_names_attr() {
  std::string s;
  for (int i = 0; i < kNumMethods; ++i) s += (i ? ", " : "") + std::to_string(i) + " " + kMethodNames[i];
  return s;
}

void EstimatorParams::validate(const char* where) const {
  const std::string w(where);
  require_at_least(where, "fit-steps", fit_steps, 10);
  require_in(where, "fit-degree", degree, 2, 6);
  require_at_least(where, "gate-min-samples", min_samples, 3);
  require_finite_positive(where, "length_scale", length_scale);
  require_finite_nonnegative(where, "theta_min", theta_min);
  require_finite_positive(where, "gate-theta-max", theta_max);
  if (theta_max <= theta_min)
    throw ParameterError(w, "gate-theta-max",
                         "must exceed theta_min " + fmt_num(theta_min) + " (got " + fmt_num(theta_max) + ")");
  require_finite_positive(where, "gate-v-max", v_max);
  require_finite_positive(where, "gate-max-v-std", max_v_std);
  require_finite_nonnegative(where, "gate-max-v-std-rel", max_v_std_rel);
  require_finite_positive(where, "gate-max-residual", max_residual);
  require_finite_nonnegative(where, "residual_floor", residual_floor);
  require_finite_nonnegative(where, "peak_min_curvature", peak_min_curvature);
  require_finite_positive(where, "peak_max_offset", peak_max_offset);
  require_finite_positive(where, "eq21_max_gradient", eq21_max_gradient);
  require_finite(where, "eq21_min_value", eq21_min_value);
}

WindowEstimate estimate_eq21(const Track& t, int k0, int k1, double ts, const EstimatorParams& p) {
  check_window(t, k0, k1, "estimate_eq21");
  WindowEstimate e;
  e.method = Method::eq21;
  e.k0 = k0, e.k1 = k1, e.made_at = k1;
  e.samples = k1 - k0;
  // Eq. (21): the formation follows the plume, so its displacement over M steps is v M ts.
  e.v = (t.centre[static_cast<size_t>(k1)] - t.centre[static_cast<size_t>(k0)]) / ((k1 - k0) * ts);
  double g = 0, z = 0;
  for (int k = k0; k <= k1; ++k) {
    g += t.filter[static_cast<size_t>(k)].g.norm() / (k1 - k0 + 1);
    z += t.filter[static_cast<size_t>(k)].z / (k1 - k0 + 1);
  }
  e.residual = g;  // the evidence that the formation sat on the peak: mean |grad z| (and mean z)
  if (e.samples < p.min_samples)
    e.reason = "window of " + std::to_string(e.samples) + " steps, need " + std::to_string(p.min_samples);
  else if (z < p.eq21_min_value)
    e.reason = "mean z " + fmt_num(z) + " below " + fmt_num(p.eq21_min_value) + ": not on a peak";
  else if (g > p.eq21_max_gradient)
    e.reason = "mean |grad z| " + fmt_num(g) + " above " + fmt_num(p.eq21_max_gradient) + ": not on the peak";
  else if (within_bounds(e, p))
    e.accepted = true;
  return e;
}

WindowEstimate estimate_peak(const Track& t, int k0, int k1, double ts, const EstimatorParams& p) {
  check_window(t, k0, k1, "estimate_peak");
  WindowEstimate e;
  e.method = Method::peak;
  e.k0 = k0, e.k1 = k1, e.made_at = k1;
  std::vector<double> tau, px, py, zp, cum_l;
  double integral = 0;
  for (int k = k0; k <= k1; ++k) {
    const FilterSnapshot& s = t.filter[static_cast<size_t>(k)];
    if (k > k0) integral += 0.5 * ts * (s.L() + t.filter[static_cast<size_t>(k - 1)].L());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(-s.hess);
    if (eig.eigenvalues().minCoeff() < p.peak_min_curvature) continue;
    const Vec2 offset = s.hess.ldlt().solve(s.g);  // H^-1 g: the peak is at r_c - H^-1 g
    if (!(offset.norm() <= p.peak_max_offset)) continue;
    const Vec2 peak = t.centre[static_cast<size_t>(k)] - offset;
    tau.push_back((k - k0) * ts);
    px.push_back(peak.x());
    py.push_back(peak.y());
    zp.push_back(s.z - 0.5 * s.g.dot(offset));  // z at the peak of the quadratic model
    cum_l.push_back(integral);
  }
  e.samples = static_cast<int>(tau.size());
  if (e.samples < p.min_samples) {
    e.reason = std::to_string(e.samples) + " steps with the peak in view, need " + std::to_string(p.min_samples);
    return e;
  }
  const Line lx = fit_line(tau, px), ly = fit_line(tau, py);
  e.v = Vec2(lx.slope, ly.slope);
  e.v_std = std::max(lx.slope_std, ly.slope_std);
  e.residual = std::hypot(lx.rms, ly.rms);
  // At a moving maximum grad z = 0, so d z_peak / dt = theta L exactly: z_peak against the
  // integral of L over time is a line of slope theta.
  const Line lt = fit_line(cum_l, zp);
  if (cum_l.back() - cum_l.front() < -1e-9) e.theta = lt.slope;
  if (v_std_ok(e, p) && within_bounds(e, p)) e.accepted = true;
  return e;
}

Combined combine(const std::vector<WindowEstimate>& estimates, Method m) {
  std::vector<double> th, vx, vy;
  for (const auto& e : estimates) {
    if (e.method != m || !e.accepted) continue;
    if (e.has_theta()) th.push_back(e.theta);
    if (e.has_v()) vx.push_back(e.v.x()), vy.push_back(e.v.y());
  }
  Combined c;
  c.windows = static_cast<int>(std::max(th.size(), vx.size()));
  if (!th.empty()) c.has_theta = true, c.theta = median(th);
  if (!vx.empty()) c.has_v = true, c.v = Vec2(median(vx), median(vy));
  return c;
}

Combined combine_final(const std::vector<WindowEstimate>& estimates, Method m) {
  if (m != Method::rls_joint && m != Method::rls_source && m != Method::marginal) return combine(estimates, m);
  Combined c;
  for (const auto& e : estimates) {
    if (e.method != m || !e.accepted) continue;
    c.windows = 1;
    if (e.has_theta()) c.has_theta = true, c.theta = e.theta;
    if (e.has_v()) c.has_v = true, c.v = e.v;
  }
  return c;
}

}  // namespace adfield
