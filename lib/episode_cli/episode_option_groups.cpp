#include "episode_cli/episode_option_groups.hpp"

#include "cli/tool.hpp"

namespace adfield {

void add_identification_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option(
         "--estimator", o.v_estimator,
         "whose accepted v drives the filter and the reconstruction: spacetime | "
         "peak | eq21 | rls-joint | marginal (the smoother's marginal likelihood, needs --recon smoother); default: "
         "marginal with the smoother, spacetime with insert")
      ->group("estimation");
  app.add_option("--theta-estimator", o.theta_estimator,
                 "whose accepted theta: spacetime | peak | rls-joint | rls-source | marginal (needs --recon smoother); "
                 "default as --estimator")
      ->group("estimation");
  app.add_flag("--known-params", o.p.known_params, "use the field's true theta and v instead of the estimates")
      ->group("estimation");
  app.add_option("--fit-steps", o.p.estimators.fit_steps, "spacetime: steps fitted (the last of each window)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--fit-degree", o.p.estimators.degree, "spacetime: degree of the polynomial shape")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-min-samples", o.p.estimators.min_samples, "gate: usable steps in a window")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-max-v-std", o.p.estimators.max_v_std,
                 "gate: standard error of v (peak, spacetime) at most this")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-max-v-std-rel", o.p.estimators.max_v_std_rel, "... or at most this fraction of |v_hat|")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-max-residual", o.p.estimators.max_residual, "gate: spacetime rms residual, in units of sigma")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-v-max", o.p.estimators.v_max, "gate: largest |v| accepted")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-theta-min", o.p.estimators.theta_min, "gate: smallest theta accepted")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--gate-theta-max", o.p.estimators.theta_max, "gate: largest theta accepted")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--identify-every", o.p.schedule.every,
                 "planners without an identification phase: steps between windows")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--identify-window", o.p.schedule.window, "... and the window's length")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--identify-after", o.p.identify_after, "rls-joint: samples at rest before its v passes the gate")
      ->capture_default_str()
      ->group("estimation");
  o.o_rerun_dv = app.add_option("--rerun-dv", o.p.rerun.dv,
                                "re-run the reconstruction when v_used moves by more than this (default: 0, at "
                                "every change, with the smoother; 0.05, the source's, with insert)")
                     ->group("estimation");
  o.o_rerun_dtheta =
      app.add_option("--rerun-dtheta", o.p.rerun.dtheta,
                     "... or theta_used by more than this fraction (default: 0 with the smoother; 0.05 with insert)")
          ->group("estimation");
}

void add_dqn_planner_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option("--detector-window", o.fp.detector.window, "dqn: W, states in the detector's moving means")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option("--detector-zmin", o.fp.detector.z_min, "dqn: stationary when the mean z >= this")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option("--detector-eps", o.fp.detector.epsilon, "dqn: ... and both mean gradient components within +-this")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option("--detector-zlost", o.fp.detector.z_lost,
                 "dqn: when the mean z over W states stays below this, search elsewhere (a destination)")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_flag("--no-settled-search", o.no_settled_search,
               "dqn: stay where the controller settles at a plume below --detector-zmin (the source's); by default "
               "a destination is chosen there, as when lost")
      ->group("dqn planner");
  app.add_option("--identify-steps", o.fp.identify_steps, "dqn: M, DQN steps after a detection before identifying")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option("--identify-phases", o.fp.identify_phases,
                 "dqn: detections that start an identification phase; later ones go to a new destination (0: all, "
                 "as the source)")
      ->capture_default_str()
      ->group("dqn planner");
  o.o_destination_distance =
      app.add_option("--destination-distance", o.fp.destination.distance_cells,
                     "dqn: d, candidates' distance, cells (default: 55 with the uncertainty rule, chosen on the tune "
                     "suite; 35, the source's, with source and toward)")
          ->group("dqn planner");
  app.add_option("--destination-candidates", o.fp.destination.candidates, "dqn: directions tried")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option("--destination-temperature", o.fp.destination.temperature,
                 "dqn: draw with probability ~ exp(w / this)")
      ->capture_default_str()
      ->group("dqn planner");
  app.add_option(
         "--destination-rule", o.destination_rule,
         "dqn: source (the thesis' eq. 22) | toward (cosine towards the unvisited centroid) | uncertainty (most "
         "posterior variance weighted by the expected concentration; needs --recon smoother); default: uncertainty "
         "with the smoother, toward with insert")
      ->group("dqn planner");
}

void add_smoother_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option("--recon", o.recon_name,
                 "insert (the source's: write the view scope, propagate) | smoother (every measurement under the "
                 "PDE, with an uncertainty map)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--smoother-every", o.p.smoother_every, "smoother: solve every N steps, propagate in between")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--uncertainty-every", o.p.uncertainty_every, "smoother: uncertainty map every N steps and at the end")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--no-empty-test", o.no_empty_test,
               "smoother: the map is always the posterior mean; by default it is the empty map wherever the "
               "measurements are better explained by sensor noise alone than by the prior (docs/recon.md)")
      ->group("reconstruction");
  app.add_flag("--signed-field", o.signed_field,
               "smoother: the field may be negative (an --initial dataset of anomalies, say): the map is the "
               "posterior mean; by default the field is a concentration and the map is max(mean, 0), the median "
               "of the Gaussian predictive pushed onto z >= 0 (coverage and NLPD are the Gaussian's; docs/recon.md)")
      ->group("reconstruction");
  app.add_flag("--no-parameter-uncertainty", o.no_param_uncertainty,
               "smoother: the uncertainty map leaves out that of theta_hat, v_hat (Laplace, delta method)")
      ->group("reconstruction");
  app.add_option("--parameter-sd-scale", o.p.param_sd_scale,
                 "smoother: theta_hat, v_hat's Laplace standard deviations times this in the map's reported "
                 "uncertainty and in param_sd (the planners' sd and the first estimate's precision rule keep 2, "
                 "what they were chosen with)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--parameter-sd-polished,!--no-parameter-sd-polished", o.p.param_sd_polished,
               "smoother: a polished estimate's theta, v covariance in the reported sd is its polish subset's "
               "(the fit subset's Laplace one times the ratio of their sizes); the planners' sd keeps the fit "
               "subset's (docs/recon.md)")
      ->group("reconstruction");
  app.add_option("--unidentified-v-sd", o.p.unidentified_v_sd,
                 "smoother: while v is unidentified, an independent sd of this much per component of v is added "
                 "to the Laplace covariance in the map's uncertainty (0: the Laplace one alone)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--unidentified-memory", o.unidentified_memory_name,
                 "smoother: while v is unidentified the map forgets a measurement over at most this many steps "
                 "(its prior's memory when that is shorter; the fits keep theirs): a map made at v = 0 cannot "
                 "move a plume. auto: the steps in which a drift of --unidentified-v-sd carries a plume one "
                 "--prior-length (224 on the repository's fields); 0: the prior's memory (docs/recon.md)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--sd-floor", o.p.smoother.sd_floor_fraction,
                 "smoother: the map's sd is the posterior's under a prior amplitude of at least this fraction of "
                 "--prior-amplitude (the mean keeps the fitted amplitude): what the map does not know where the "
                 "data so far have seen only noise or a plume's edge (0: the fitted amplitude's sd)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--sd-plume-gain", o.p.smoother.sd_plume_gain,
                 "smoother: the map's sd is the posterior's under a prior amplitude that follows the map, "
                 "sqrt(a^2 + (G u)^2) where its mean is u (a: the fitted amplitude or the floor; the mean keeps "
                 "the stationary prior): a plume's cells get a plume's spread (0: the stationary amplitude's sd)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--sd-background", o.p.smoother.sd_background,
                 "smoother: the reported sd's amplitude away from the plume, as a fraction B of a: sqrt((B a)^2 + "
                 "(G u)^2) (1: a itself)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--variance-stride", o.p.smoother.variance_stride,
                 "smoother: variance exact every N-th cell, bilinear between (0: length / 4)")
      ->capture_default_str()
      ->group("reconstruction");
}

void add_marginal_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option("--marginal-every", o.p.marginal_every,
                 "smoother: the marginal-likelihood estimate of theta, v at most every N steps (0: never)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--marginal-every-first", o.p.marginal_every_first,
                 "smoother: the same, until a marginal estimate is accepted (0: --marginal-every)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--marginal-confirm-after", o.p.marginal_confirm_after,
                 "smoother: the marginal estimate after the first accepted one is due this many steps after it "
                 "(at the next window or schedule step), not --marginal-every later (0: --marginal-every)")
      ->capture_default_str()
      ->group("estimation");
  app.add_flag("--marginal-gate", o.p.marginal_gate,
               "smoother: a marginal estimate must also gain 2 nats on the parameters in use, and one that "
               "contradicts the accepted estimate beyond 3 standard errors is held until the next confirms it")
      ->group("estimation");
  app.add_flag("--no-marginal-starts", o.no_marginal_starts,
               "smoother: the marginal estimate starts from the parameters in use (or the window's spacetime "
               "estimate) only, not from the best of those, the other estimators' and a coarse grid, and the "
               "first one accepted need not gain 2 nats on the parameters in use nor be precise or confirmed")
      ->group("estimation");
  app.add_flag("--no-mirror-check", o.no_mirror_check,
               "smoother: the first marginal estimate accepted is the search's optimum alone; by default the one "
               "that would be accepted is checked by a search from its v's mirror images (a component's sign "
               "flipped) where their likelihood comes within 10 nats of it, and a better optimum found there is "
               "judged instead")
      ->group("estimation");
  app.add_option("--marginal-schedule", o.marginal_schedule_name,
                 "smoother: besides the planner's identification windows, the marginal estimate also runs on "
                 "the schedule's steps (--identify-every, --identify-window; at most every --marginal-every) "
                 "outside the planner's identification phase: while v is unidentified (unidentified), "
                 "always, or never (off: dqn asks only in its identification windows)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--marginal-at-end", o.marginal_at_end_name,
                 "smoother: a marginal estimate at the last step too, whatever its spacing (--marginal-every), so "
                 "that the final map's theta, v use every step's data: while v is unidentified (unidentified), "
                 "always, or never (off)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--marginal-search", o.marginal_search_name,
                 "smoother: the marginal estimate searches from its best start by Newton steps, with the simplex "
                 "from where they stopped only where they do not converge (newton), or by the simplex alone "
                 "(simplex, the method before)")
      ->capture_default_str()
      ->group("estimation");
  app.add_option("--polish-measurements", o.p.smoother.polish_max_measurements,
                 "smoother: an accepted marginal estimate of theta, v is refined by a Newton step on every q-th "
                 "step so that at most this many measurements enter (0: not refined)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--final-polish-measurements", o.p.smoother.final_polish_max_measurements,
                 "smoother: ... at most this many for the estimate at the last step, which the final map uses "
                 "(0: as --polish-measurements)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--polish-full-stencil", o.polish_full_stencil,
               "smoother: the polish's Newton step before the last step makes its own Hessian (11 evaluations, "
               "the method before) instead of the fit subset's scaled by the subsets' sizes (5-6)")
      ->group("reconstruction");
  app.add_flag("--newton-saddle-free,!--no-newton-saddle-free", o.p.smoother.newton_saddle_free,
               "smoother: the marginal estimate's Newton search takes a saddle-free step where minus the Hessian "
               "is not positive definite, and a shortened one where its step would leave theta > 0, instead of "
               "handing over to the simplex there (on by default; --no-newton-saddle-free: the simplex there, "
               "the method before; docs/recon.md)")
      ->group("reconstruction");
}

void add_prior_options(CLI::App& app, EpisodeOptions& o) {
  app.add_option("--prior-length", o.p.smoother.length, "smoother: prior correlation length, cells (start of the fit)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--prior-amplitude", o.p.smoother.amplitude, "smoother: prior standard deviation (start of the fit)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--fixed-prior", o.fixed_prior,
               "smoother: keep --prior-length/--prior-amplitude (no marginal-likelihood fit)")
      ->group("reconstruction");
  app.add_option("--prior-fit-measurements", o.p.smoother.fit_max_measurements,
                 "smoother: the fit uses every q-th step so that at most this many measurements enter")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--no-model-error", o.no_model_error,
               "smoother: do not fit the model-error sd tau (added to the sensor noise) with the prior")
      ->group("reconstruction");
  app.add_option("--prior-memory", o.p.smoother.memory,
                 "smoother: the prior's memory lambda, steps: measurements k, k' correlate as exp(-|k - k'| / "
                 "lambda) on top of the PDE (0: never forgets; start of the fit)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--prior-amplitude-min", o.p.smoother.amplitude_min,
                 "smoother: the fitted amplitude (the prior's sd, field units) is at least this, also where the "
                 "measurements so far are noise: what the map does not know where it has not measured")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--prior-amplitude-data-max", o.p.smoother.amplitude_data_max,
                 "smoother: the fitted amplitude is at most this times the largest |measurement| (0: no such bound)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--prior-refit-data-growth", o.p.prior_refit_data_growth,
                 "smoother: fit the prior again whenever the number of measurements has grown this many-fold "
                 "since the last fit (> 1)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_option("--prior-refit-growth", o.p.prior_refit_growth,
                 "smoother: fit the prior again when the largest |measurement| so far has grown this many-fold "
                 "since the last fit and is at least 5 sigma (0: only at re-runs, when the measurements have "
                 "grown --prior-refit-data-growth-fold, and at the end)")
      ->capture_default_str()
      ->group("reconstruction");
  app.add_flag("--prior-anisotropic", o.anisotropic,
               "smoother: fit the prior's column length apart from its row length")
      ->group("reconstruction");
  app.add_flag("--no-memory", o.no_memory, "smoother: do not fit the memory lambda (keep --prior-memory)")
      ->group("reconstruction");
}

}  // namespace adfield
