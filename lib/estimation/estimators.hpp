#pragma once
// Window estimators of the advection v and the diffusion theta (docs/estimation.md), each over a
// range [k0, k1] of the formation's track, each gated on its own evidence before anything uses it:
//  * eq21      — the source's eq. (21): the centre's displacement over the window / its duration
//                (v only; quantised to dx / (window * ts));
//  * peak      — the peak r_c - H^-1 grad z of the filter's quadratic model, a least-squares line
//                through it over the window (v), and theta = d z_peak / dt / L_peak, exact at a
//                moving maximum of any field;
//  * spacetime — the raw measurements fitted in the formation's moving frame by the exact PDE
//                solution of a polynomial initial shape, z(r, tau) = exp(theta tau lap) F(r - r0 - v tau)
//                with F of degree 4: F by linear least squares, (theta, v) by a Nelder-Mead search
//                on the residual (variable projection), v's standard error from the Jacobian.
// The RLS estimators of identifier.hpp stay for comparison (methods rls-joint and rls-source).
#include <limits>
#include <string>
#include <vector>

#include "estimation/track.hpp"
#include "sensing/formation.hpp"

namespace adfield {

enum class Method : int { eq21 = 0, peak, spacetime, rls_joint, rls_source, marginal };
inline constexpr int kNumMethods = 6;
/// "eq21", "peak", "spacetime", "rls-joint", "rls-source", "marginal" (the smoother's marginal
/// likelihood over the whole history, lib/recon/smoother.hpp; made by the episode loop).
const char* method_name(Method m);
/// Parses a method name; throws UsageError naming option and the known names.
Method parse_method(const std::string& option, const std::string& name);
/// "0 eq21, 1 peak, ..." for the files' names attributes.
std::string method_names_attr();

struct EstimatorParams {
  int fit_steps = 90;         ///< spacetime: the fit covers the last fit_steps steps up to the window's end
  int degree = 5;             ///< spacetime: degree of F (2..6)
  double length_scale = 8.0;  ///< spacetime: coordinates are divided by this (conditioning), length
  // The gate (every estimator; each applies the checks its evidence allows).
  int min_samples = 30;  ///< usable steps in the window
  /// Bounds of an accepted theta, length^2 / time. Below 0.1 a plume spreads by sqrt(2 theta t) <= 2.4
  /// length over a 300-step episode (ts 0.1), a tenth of a blob's width: estimates there were a
  /// search run down its lower wall, not a diffusion (docs/recon.md; 0.02 before).
  double theta_min = 0.1;
  double theta_max = 20.0;
  double v_max = 5.0;                ///< bound of an accepted |v|, length / time
  double max_v_std = 0.05;           ///< peak, spacetime: standard error of each v component at most this,
  double max_v_std_rel = 0.2;        ///< ... or at most this fraction of |v_hat| (noisier sensors, faster plumes)
  double max_residual = 3.0;         ///< spacetime: rms residual at most this times sigma
  double residual_floor = 0.05;      ///< spacetime: ... and at least this (model error at sigma ~ 0)
  double peak_min_curvature = 0.02;  ///< peak: smallest eigenvalue of -H, concentration / length^2
  double peak_max_offset = 6.0;      ///< peak: |H^-1 grad z| at most this, length (the peak near the formation)
  double eq21_max_gradient = 0.6;    ///< eq21: mean |grad z| over the window at most this (on the peak)
  double eq21_min_value = 13.0;      ///< eq21: ... and mean z at least this (the detector's z_min)

  void validate(const char* where) const;
};

/// One estimate from one window, with the gate's verdict.
struct WindowEstimate {
  Method method = Method::eq21;
  int made_at = -1;                                         ///< step at which it was made
  int k0 = 0, k1 = 0;                                       ///< window
  double theta = std::numeric_limits<double>::quiet_NaN();  ///< NaN: this method gives no theta
  Vec2 v = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
  double residual = std::numeric_limits<double>::quiet_NaN();  ///< rms fit residual (method's units)
  double v_std = std::numeric_limits<double>::quiet_NaN();     ///< standard error of v (per component, max)
  int samples = 0;
  bool accepted = false;
  std::string reason;  ///< why not accepted ("" when accepted)

  bool has_theta() const { return theta == theta; }
  bool has_v() const { return v.x() == v.x(); }
};

WindowEstimate estimate_eq21(const Track& t, int k0, int k1, double ts, const EstimatorParams& p);
WindowEstimate estimate_peak(const Track& t, int k0, int k1, double ts, const EstimatorParams& p);
/// guess: a starting point for the search (theta, v); the search also starts from theta = 0.5, v = 0.
WindowEstimate estimate_spacetime(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                                  double sigma, const EstimatorParams& p, double guess_theta, const Vec2& guess_v);

/// The bounds every method shares (|v| <= v_max, theta in [theta_min, theta_max] where given):
/// false with e.reason set when one fails.
bool within_bounds(WindowEstimate& e, const EstimatorParams& p);
/// The standard-error gate: v_std within max(max_v_std, max_v_std_rel |v|); false with the reason set.
bool v_std_ok(WindowEstimate& e, const EstimatorParams& p);
/// Throws ParameterError unless 0 <= k0 < k1 < t.size().
void check_window(const Track& t, int k0, int k1, const char* where);

/// The residual sum of squares of the spacetime model at (theta, v) over [k0, k1] (F solved for);
/// exposed for tests.
double spacetime_rss(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                     const EstimatorParams& p, double theta, const Vec2& v);
/// The spacetime model's projected residual vector at (theta, v) over [k0, k1] and, with jacobian,
/// its derivative in (theta, v_x, v_y) by variable projection, the one the search steps with;
/// exposed for tests.
Eigen::VectorXd spacetime_residuals(const Track& t, int k0, int k1, double ts, const FormationParams& f, double dx,
                                    const EstimatorParams& p, double theta, const Vec2& v,
                                    Eigen::MatrixXd* jacobian = nullptr);

/// The accepted estimates of one method combined: the component-wise median over windows, so
/// that one bad window among three does not move it.
struct Combined {
  bool has_theta = false, has_v = false;
  double theta = 0.0;
  Vec2 v = Vec2::Zero();
  int windows = 0;
};
Combined combine(const std::vector<WindowEstimate>& estimates, Method m);
/// What the episode uses from method m: combine() for the window estimators; for the RLS ones
/// and marginal, whose latest estimate already uses every sample, the latest accepted one.
Combined combine_final(const std::vector<WindowEstimate>& estimates, Method m);

}  // namespace adfield
