#pragma once
// One episode of the low-fidelity loop: measure, filter, identify, reconstruct, plan, move.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "estimation/estimators.hpp"
#include "estimation/identifier.hpp"
#include "estimation/kalman.hpp"
#include "field/series.hpp"
#include "planning/planner.hpp"
#include "recon/reconstruction.hpp"
#include "recon/smoother.hpp"
#include "sensing/mobility.hpp"

namespace adfield {

/// How the map is made: the source's write-and-propagate (insert) or the PDE-constrained smoother.
enum class ReconMethod { insert, smoother };
const char* recon_method_name(ReconMethod m);
/// Throws UsageError "<what>: ..." for an unknown name.
ReconMethod parse_recon_method(const std::string& what, const std::string& name);

/// When the smoother's marginal estimator runs besides the planner's identification windows: never
/// (off), on the schedule's steps (or at the last step) while v is unidentified, or always. A planner with its
/// own identification phase (dqn) offers windows only when its detector fires; one whose first
/// window left v unidentified would otherwise never be asked again (docs/recon.md).
enum class MarginalSchedule { off, unidentified, always };
const char* marginal_schedule_name(MarginalSchedule m);
/// Throws UsageError "<what>: ..." for an unknown name.
MarginalSchedule parse_marginal_schedule(const std::string& what, const std::string& name);

/// How the marginal estimate searches from its best start: Newton steps, with the simplex from where
/// they stopped only where they do not converge (newton), or the simplex alone (simplex, the method
/// before).
enum class MarginalSearch { newton, simplex };
const char* marginal_search_name(MarginalSearch m);
/// Throws UsageError "<what>: ..." for an unknown name.
MarginalSearch parse_marginal_search(const std::string& what, const std::string& name);

/// When a change of theta_used, v_used re-runs the reconstruction from k = 0.
struct RerunThresholds {
  double dv = 0.05;      ///< |v_new - v_used| above this, length / time
  double dtheta = 0.05;  ///< |theta_new - theta_used| above this fraction of theta_used
};

/// insert: the source's 0.05 and 5 % (a re-run propagates every frame again). The smoother: every
/// change (0, 0), as a re-run costs one factorisation; a map kept on a v 0.036 off the estimate in
/// use ended at e_M/sum|z| 0.67 where the estimate's gave 0.10 (docs/recon.md).
RerunThresholds default_rerun(ReconMethod recon);

struct EpisodeParams {
  FormationParams formation;
  FilterParams filter;
  IdentifierParams identifier;  ///< the RLS estimators (rls-joint, rls-source)
  EstimatorParams estimators;   ///< the window estimators and their gates
  IdentifySchedule schedule;    ///< windows offered by planners without an identification phase
  double sigma = 0.1;           ///< measurement noise std
  ViewScopeMode view_scope = ViewScopeMode::estimate;
  /// Which estimator's accepted estimates drive the filter's prediction and the reconstruction.
  Method v_estimator = Method::spacetime;
  Method theta_estimator = Method::spacetime;
  /// Use the field file's true theta and v for prediction and reconstruction (an upper bound on
  /// what identification can give); the estimates are still computed and recorded.
  bool known_params = false;
  int identify_after = 60;  ///< rls-joint: samples (steps at rest) before its v passes the gate
  int refine_every = 25;    ///< steps between RLS refreshes
  RerunThresholds rerun;    ///< re-run the reconstruction from k = 0 when theta_used, v_used move by more
  int steps = -1;           ///< T_max; -1: the field file's steps
  int save_every = 10;      ///< keep every N-th reconstructed frame (0: none)
  ReconMethod recon = ReconMethod::insert;
  SmootherParams smoother;
  int smoother_every = 10;  ///< smoother: solve every N steps; in between its map is propagated
  /// smoother: the prior is also fitted again when the largest |measurement| so far has grown this
  /// many-fold since the last fit and is at least 5 sigma: a plume met after the fit, whose
  /// amplitude the fit could not know (docs/recon.md). 0: only at re-runs, whenever the
  /// measurements have grown prior_refit_data_growth-fold, and at the end.
  double prior_refit_growth = 4.0;
  /// smoother: the prior is fitted again whenever the number of measurements has grown this
  /// many-fold since the last fit (> 1; docs/recon.md: 1.5 chosen on the tune suite against 2, the doubling before,
  /// and 1.2)
  double prior_refit_data_growth = 1.5;
  int marginal_every = 50;  ///< smoother: the marginal-likelihood estimate of theta, v at most every N steps (0: never)
  /// smoother: the same, before the first marginal estimate is accepted (0: marginal_every)
  int marginal_every_first = 0;
  /// smoother: the estimate after the first accepted one is due this many steps after it (at the
  /// planner's next window or schedule step), not marginal_every: a first estimate with theta 40-70 %
  /// high made the lawnmower's map worse for 50 steps on test-field-1 (docs/recon.md). 0: marginal_every.
  int marginal_confirm_after = 25;
  /// smoother: the marginal estimate must also gain 2 nats on the parameters in use, and one that
  /// contradicts the accepted estimate is held until confirmed (marginal_gate.hpp; off: measured
  /// to cost identification, docs/recon.md)
  bool marginal_gate = false;
  /// smoother: the marginal estimate starts from the best (by its likelihood) of the start given,
  /// the other estimators' estimates and, until one is accepted, a coarse grid; the first one
  /// accepted must gain 2 nats on the parameters in use and be precise (v's sd in the map at most
  /// 0.1) or confirmed by the previous fit (smoother_map.cpp)
  bool marginal_starts = true;
  /// smoother: the first marginal estimate that would be accepted is checked against a search from
  /// its v's mirror images (either component's sign flipped, or both) where their likelihood comes
  /// near; a better optimum found there is judged instead (smoother_map.cpp, docs/recon.md)
  bool mirror_check = true;
  /// smoother: the marginal estimate also on the schedule's steps (above) while v is unidentified
  MarginalSchedule marginal_schedule = MarginalSchedule::unidentified;
  /// smoother: a marginal estimate at the last step too, whatever its spacing from the one before,
  /// so that the final map's theta, v use the steps since: always, while v is unidentified, or
  /// never (docs/recon.md: always lowers the tune suite's final errors; it redraws borderline
  /// identifications both ways)
  MarginalSchedule marginal_at_end = MarginalSchedule::always;
  /// smoother: the marginal estimate's search from its best start: Newton steps (the simplex where
  /// they do not converge), or the simplex alone (docs/recon.md)
  MarginalSearch marginal_search = MarginalSearch::newton;
  /// smoother: where the measurements are better explained by no field at all (sensor noise
  /// alone) than by the prior's marginal likelihood, the map is the empty one; its uncertainty
  /// stays the smoother's (docs/recon.md: the posterior mean of four noise readings put a trace of
  /// noise where the field is 0, a map worse than the empty one). false: the mean always.
  bool empty_test = true;
  /// smoother: the field is a concentration (>= 0, as adfield-gen's blobs make it): the map
  /// reported is max(mean, 0) (SmootherMap::map). Where the mean goes negative (a lobe the prior
  /// extrapolates beside a plume) that map is nowhere farther from the truth; the planners and the
  /// calibration keep the Gaussian predictive. false (--signed-field): the mean, for a field that
  /// can be negative (an --initial dataset of anomalies, say).
  bool nonnegative_map = true;
  int uncertainty_every = 100;    ///< smoother: the uncertainty map at every N-th step (and the last)
  bool param_uncertainty = true;  ///< smoother: add theta, v's uncertainty to the map's (not with known_params)
  /// smoother: theta, v's Laplace standard deviations times this before they enter the reported
  /// map sd and param_sd (the planners' sd and the first estimate's precision rule keep 2, what
  /// they were chosen with). 1, the Laplace covariance as it is, chosen on the tune suite with
  /// sd_plume_gain 1 by the map's NLPD against 2 (docs/recon.md: at 2, before the two were told
  /// apart, the sd of theta, v was 2-3 times their errors at the end).
  double param_sd_scale = 1.0;
  /// smoother: a polished estimate's covariance is its polish subset's (the fit subset's Laplace
  /// one times the ratio of their sizes), in the reported sd (docs/recon.md); false: the fit
  /// subset's whatever the estimate's.
  bool param_sd_polished = false;
  /// smoother: while v is unidentified, an independent sd of this much per component of v is added
  /// to the Laplace covariance in the map's uncertainty: the Laplace covariance at v = 0, not an
  /// optimum, is no measure of what the map does not know about the drift (0: the Laplace one;
  /// 0.5 chosen on the tune suite by the NLPD at k = 100 against 0 and 1, docs/recon.md)
  double unidentified_v_sd = 0.5;
  /// smoother: while v is unidentified the map forgets a measurement over at most this many steps
  /// (its prior's memory when that is shorter; the fits keep theirs): a map made at v = 0 cannot
  /// move a plume. kDerivedMemory (the default): the steps in which a drift of unidentified_v_sd
  /// carries a plume one prior length, smoother.length dx / (unidentified_v_sd ts), 224 on the
  /// repository's fields; 0: the prior's memory. On the tune suite it takes the lawnmower's largest
  /// rise 1.26 -> 0.11 and costs 0.13-0.18 nats of NLPD at k = 100 (docs/recon.md).
  static constexpr double kDerivedMemory = -1.0;
  double unidentified_memory = kDerivedMemory;
  /// unidentified_memory in steps for cells of dx and steps of ts (0: no cap).
  double unidentified_memory_steps(double dx, double ts) const;
  double reward_a = 0.01;  ///< the training reward, recorded for comparison:
  double r_max = 1000.0;   ///< a * sum_Gamma z per step, -R_max on leaving, +R_max at T_max

  void validate(const char* where) const;
};

/// Everything an episode produced, one entry per step k = 0..K-1.
struct EpisodeRecord {
  std::string planner;
  std::string recon = "insert";  ///< recon_method_name of the map below
  Cell start;
  std::uint64_t seed = 0;
  std::vector<Cell> centre;
  std::vector<int> action;  ///< action taken at k (-1 at the last step)
  std::vector<int> mode;    ///< planner Mode of the action at k (-1 at the last step)
  std::vector<std::array<double, 4>> measurements;
  std::vector<CooperativeKF::Vec> filter_state;  ///< [z_c, dz/dx, dz/dy, Hxx, Hxy, Hyy]
  std::vector<CooperativeKF::Vec> filter_var;    ///< diagonal of P
  std::vector<double> theta_source, theta_joint, theta_used;
  std::vector<Vec2> v_joint, v_used;
  std::vector<double> e_map, field_mass;  ///< e_M(k) and sum |z(k)|
  std::vector<double> reward;             ///< reward of the step into k (0 at k = 0; +-R_max at the end)
  double episode_return = 0.0;
  std::vector<int> saved_k;
  std::vector<Frame> saved_frames;
  Frame final_frame;                         ///< the reconstruction at the last step
  int identified_at = -1;                    ///< first step at which v_used came from an accepted estimate (-1: never)
  std::vector<WindowEstimate> estimates;     ///< every estimator's estimate at every refresh, with its verdict
  std::vector<int> reruns;                   ///< steps at which the reconstruction was re-run from k = 0
  std::vector<double> rmse;                  ///< root mean square of z - z_hat over all cells, per step
  std::vector<int> uncertainty_k;            ///< smoother: steps with an uncertainty map
  std::vector<Frame> uncertainty;            ///< posterior standard deviation per cell at those steps
  std::vector<double> coverage2, nlpd;       ///< share of interior cells within +-2 sd; mean negative log density
  std::vector<double> coverage1, coverage3;  ///< ... within +-1 sd and +-3 sd (the calibration curve)
  std::vector<Eigen::Vector3d> param_sd;  ///< standard deviations of theta, vx, vy behind those maps (NaN: none added)
  struct PriorFit {
    int k;
    double length, amplitude, model_sd, lml_per_measurement;
    int measurements;
    double memory;      ///< lambda, steps (0: never forgets)
    double length_col;  ///< the columns' length, cells (length where the fit is isotropic)
  };
  std::vector<PriorFit> prior_fits;  ///< smoother: the marginal-likelihood fits of the prior
  /// smoother: the solves whose measurements favoured no field at all (EpisodeParams::empty_test),
  /// so that the map from them on (until the next solve) is the empty one
  std::vector<int> empty_map_k;
  double seconds_smoother_factor = 0, seconds_smoother_mean = 0, seconds_smoother_variance = 0,
         seconds_smoother_fit = 0, seconds_smoother_marginal = 0;  // marginal: within seconds_identify
  PlannerLog planner_log;               ///< detections and destinations (planners that make them)
  std::string end_reason;               ///< "t_max", "left_domain" or "wall" (high fidelity)
  std::vector<RobotPoses> robot_poses;  ///< high fidelity: true, odometry and localised poses per step
  double seconds_solver = 0, seconds_filter = 0, seconds_error = 0, seconds_planner = 0, seconds_identify = 0;

  int steps() const { return static_cast<int>(centre.size()); }
};

/// Throws ParameterError "<what>: outside the domain or closer than h ..." unless the formation
/// fits at start.
void check_start(const Grid& grid, const FormationParams& f, Cell start, const std::string& what);

/// Runs one episode from start; throws ParameterError when the formation does not fit there.
/// mobility: how the formation moves and localises (nullptr: the low-fidelity grid).
EpisodeRecord run_episode(const FieldSeries& field, const EpisodeParams& params, Planner& planner, Cell start,
                          std::uint64_t seed, Mobility* mobility = nullptr);

/// n reproducible random starts where the whole formation is on the grid.
std::vector<Cell> random_starts(const Grid& grid, const FormationParams& f, int n, std::uint64_t seed);

/// A per-episode seed derived from a run seed and an index (splitmix64).
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index);

}  // namespace adfield
