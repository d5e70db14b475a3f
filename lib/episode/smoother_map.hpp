#pragma once
// The smoother's map over an episode (docs/recon.md), driven by the episode loop (episode.cpp):
// measurements added every step, a solve every smoother_every steps, at re-runs, prior fits and
// uncertainty steps, and the map propagated in between; the prior refitted at re-runs, whenever
// the measurements have grown 1.5-fold (prior_refit_data_growth) or their largest magnitude has grown
// (prior_refit_growth), and at the end; the marginal-likelihood estimate of theta, v; the uncertainty map.
#include <array>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "episode/episode.hpp"
#include "episode/marginal_gate.hpp"
#include "field/solver.hpp"
#include "recon/smoother.hpp"

namespace adfield {

class SmootherMap {
 public:
  SmootherMap(const FieldSeries& field, const EpisodeParams& p, const FieldParams& start, int steps);
  /// The four measurements at step k, at the positions the robots believe they are at.
  void measure(int k, const std::array<Vec2, 4>& positions, const std::array<double, 4>& meas);
  /// The map at step k; last: the final step (solve and fit regardless of the schedule).
  /// force: solve now (a planner asks for the posterior); without a rerun or last step no prior fit.
  const Frame& update(int k, bool rerun, const FieldParams& params, bool last, EpisodeRecord& rec, bool force = false);
  /// The marginal-likelihood estimate of theta, v from every measurement so far (at most every
  /// marginal_every steps, the one after the first accepted at most marginal_confirm_after, from
  /// 100 measurements on; whatever the spacing when at_end: the last step with marginal_at_end),
  /// as a row of the estimates table, searched from start and judged against in_use, the
  /// parameters the map uses (marginal_gate.hpp).
  void estimate(int k, const FieldParams& start, const FieldParams& in_use, std::vector<WindowEstimate>& out,
                bool at_end = false);
  bool uncertainty_step(int k, bool last) const { return last || k % p_.uncertainty_every == 0; }
  /// The posterior standard deviation at step k (the map must have been solved at k): the map's
  /// variance for the parameters used, plus (param_uncertainty) that of theta, v themselves, with
  /// unidentified_v_sd added to v's while v is unidentified (v_identified false). reported: as
  /// recorded, calibrated (the smoother's sd amplitude floor and plume gain; theta, v's covariance
  /// parameter_covariance(true)); false: as the planners read it, with what their rules were
  /// chosen with (the fitted amplitude; parameter_covariance(false)), so that their paths do not
  /// move with the report's calibration.
  Frame uncertainty(int k, bool v_identified, Eigen::Vector3d* param_sd = nullptr, bool reported = true);
  bool solved_at(int k) const { return solved_at_ == k; }
  /// The map reported (the record's frames, e_M, RMSE): with nonnegative_map max(mean, 0), the
  /// median of the Gaussian predictive pushed onto z >= 0, for a non-negative truth nowhere
  /// farther from it than the mean; else the mean.
  const Frame& map() const { return p_.nonnegative_map ? clipped_ : zhat_; }
  /// The Gaussian predictive's mean: what the planners and the calibration (coverage, NLPD) use.
  const Frame& predictive_mean() const { return zhat_; }
  /// The smoother's time split, into the record.
  void times(EpisodeRecord& rec) const;

 private:
  const EpisodeParams& p_;
  Smoother sm_;
  Solver solver_;
  Frame zhat_;                  // the posterior mean (propagated between solves)
  Frame clipped_;               // max(zhat_, 0), with nonnegative_map
  double unidentified_memory_;  // the map's memory cap while v is unidentified, steps (0: none)
  int fitted_m_ = 0, solved_at_ = -1, last_marginal_ = -1;
  int first_accepted_at_ = -1;   // the step of the first marginal estimate accepted (-1: none yet)
  FieldParams polished_;         // the last accepted estimate that was polished, ...
  int polished_samples_ = 0;     // ... and its polish subset's size (0: none)
  double fitted_max_abs_y_ = 0;  // the largest |measurement| at the last prior fit
  bool prior_fit_due(int m, bool rerun, bool last) const;
  bool accepted() const { return first_accepted_at_ >= 0; }  // a marginal estimate was accepted
  bool first_precise(WindowEstimate& e);
  void polish(WindowEstimate& e, bool final_step);
  /// theta, v's covariance at the parameters in use, the fit subset's Laplace one scaled: reported,
  /// by param_sd_scale^2 and (param_sd_polished) for a polished estimate by the fit subset's size
  /// over the polish's; else by kRuleSdScale^2.
  Eigen::Matrix3d parameter_covariance(bool reported);
  Smoother::ParamFit search(const FieldParams& from);
  /// Whether fit may be accepted, or else e.reason: converged, within the bounds and off the search
  /// box's wall; when first (no estimate accepted yet), also gain (set) >= kFirstMargin nats on
  /// in_use and first_precise.
  bool admissible(WindowEstimate& e, const Smoother::ParamFit& fit, const FieldParams& in_use, bool first,
                  double& gain);
  /// fit's log likelihood over the fit subset minus that of in_use, the parameters the map uses.
  double gain_over(const Smoother::ParamFit& fit, const FieldParams& in_use);
  /// The first estimate that would be accepted, checked: the better of fit's optimum and the one
  /// searched from the most likely of v's mirror images, where that comes within kMirrorWindow of it.
  Smoother::ParamFit mirror_search(const Smoother::ParamFit& fit);
  std::vector<std::pair<int, Vec2>> candidates_;  // the first-acceptance candidates so far: step, v
  MarginalGate gate_;
};

}  // namespace adfield
