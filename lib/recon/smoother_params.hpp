#pragma once
// The smoother's configuration and its prior's hyperparameters (smoother.hpp, docs/recon.md).

namespace adfield {

struct SmootherParams {
  double length = 14.0;            ///< prior correlation length l, cells (start of the search when fitting)
  double amplitude = 10.0;         ///< prior standard deviation a, field units (likewise)
  bool fit = true;                 ///< choose l and a by the marginal likelihood
  int fit_max_measurements = 300;  ///< the fit uses every q-th step so that at most this many enter
  /// An accepted marginal estimate of theta, v is polished by a Newton step on every q-th step's
  /// measurements, at most this many (0: never; no polish when the fit's subset holds them all).
  int polish_max_measurements = 600;
  /// ... at most this many for the estimate at the episode's last step, which the final map uses
  /// (every 2nd step of a 300-step episode; 0: polish_max_measurements). On the tune suite the
  /// lawnmower's v within 0.05 went 0.895 -> 0.91 and theta within 10 % 0.815 -> 0.85 at 4 % more
  /// time; every step (1300) gave 0.93 / 0.85 at 30 % more (docs/recon.md).
  int final_polish_max_measurements = 900;
  /// The polish's Newton step before the last step uses the fit subset's Hessian at the estimate,
  /// scaled by the two subsets' sizes, where one is at hand (5-6 evaluations); false: its own, by
  /// the full stencil (11), as the last step's always does.
  bool polish_scaled_hessian = true;
  /// The marginal estimate's Newton search steps on where minus the Hessian is not positive
  /// definite (saddle-free: its eigenvalues' magnitudes) or the step would leave theta > 0
  /// (shortened), instead of handing over to the simplex there (newton_polish, marginal.hpp):
  /// 8 % faster for the lawnmower, the sweep the same with the mirror check and the confirming
  /// estimate (docs/recon.md). Off: the method before.
  bool newton_saddle_free = true;
  /// The axis propagators' powers in closed form where they hold (axis_kernel.hpp: a cell Peclet
  /// number below 2); false: the binary powers everywhere, the method before (the same values
  /// within 1e-14; bench/smoother's baseline row).
  bool closed_form_powers = true;
  double fit_tolerance = 0.05;  ///< a fitted prior within this fraction of the current one is not applied
  double length_min = 2.0, length_max = 60.0;        ///< search bounds, cells
  double amplitude_min = 1e-3, amplitude_max = 1e4;  ///< search bounds
  /// > 0: the fitted a is also at most this times the largest |measurement| so far. A larger one
  /// is the nugget (a fraction of a^2) posing as noise, not a field (docs/recon.md).
  double amplitude_data_max = 4.0;
  /// > 0: the variance is the posterior's under a prior amplitude of at least this fraction of
  /// `amplitude` (the prior's stated scale), while the mean keeps the fitted one: where the data so
  /// far have seen only noise or a plume's edge, the fitted a is a fraction of what the unseen
  /// field holds (docs/recon.md; 0.45 chosen on the tune suite). 0: the fitted amplitude's variance.
  double sd_floor_fraction = 0.45;
  double sd_amplitude_floor() const { return sd_floor_fraction * amplitude; }
  /// > 0: the variance (the reported one, as the floor's) is the posterior's under a prior whose
  /// amplitude follows the map: at a point whose posterior mean is u, sqrt(a_b^2 + (g u)^2), a_b
  /// the fitted amplitude or the floor, g this gain; the mean, the estimates and the likelihoods
  /// keep the stationary prior. A plume's cells get the spread a plume has, the empty ones keep
  /// a_b (docs/recon.md: 1 chosen on the tune suite by the map's NLPD against 0 and 2). 0: the
  /// stationary amplitude's variance.
  double sd_plume_gain = 1.0;
  /// The plume's amplitude away from the plume, as a fraction of a_b: sqrt((b a_b)^2 + (g u)^2)
  /// (with sd_plume_gain, or alone). 1: a_b itself, as before.
  double sd_background = 1.0;
  int variance_stride = 0;      ///< variance exact every s-th interior cell, bilinear between; 0: max(1, round(l / 4))
  double model_sd = 0.0;        ///< tau: model error added to the noise, sigma^2 + tau^2 (start of the fit)
  bool fit_model_error = true;  ///< fit tau with l and a (captures the error of theta_hat, v_hat and the prior)
  double model_sd_min = 1e-3, model_sd_max = 1e3;  ///< search bounds of tau
  double nugget = 1e-6;  ///< added to sigma^2 as a fraction of a^2 (keeps S positive definite at sigma = 0)
  /// lambda, steps: two measurements' prior covariance is multiplied by exp(-|k - k'| / lambda),
  /// the field's departure from the PDE with theta_hat, v_hat forgotten over lambda steps (docs/recon.md).
  /// 0: never (the PDE alone). The map's until the first prior fit, and that fit's start.
  double memory = 30.0;
  bool fit_memory = true;  ///< fit lambda with l, a, tau
  /// Fit the columns' length apart from the rows' (an anisotropic kernel, Kc with l_c); false: one l.
  bool fit_anisotropic = false;
  double memory_min = 2.0;  ///< search bound, steps
  double memory_max = 1e4;  ///< search bound, steps; a fit at this bound means never (0)

  void validate(const char* where) const;
};

/// The prior's hyperparameters.
struct SmootherPrior {
  double length = 14.0;
  double amplitude = 10.0;
  double model_sd = 0.0;    ///< tau, added to the sensor noise
  double memory = 0.0;      ///< lambda, steps (0: never forgets)
  double length_col = 0.0;  ///< l_c, the columns' length, cells (0: length, isotropic)
  double col_length() const { return length_col > 0 ? length_col : length; }
};

}  // namespace adfield
