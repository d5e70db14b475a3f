#pragma once
// Aggregates over episodes for recon-eval: e_M(k) mean/min/max over files, and per-file rows.
#include <string>
#include <vector>

#include "episode/episode_file.hpp"

namespace adfield {

struct Aggregate {
  std::vector<int> count;  ///< episodes still running at step k
  std::vector<double> e_mean, e_min, e_max, norm_mean, norm_min, norm_max;
};

/// k-wise statistics over the episodes that reached step k.
Aggregate aggregate(const std::vector<EpisodeSummary>& eps);

/// Throws InputError naming two files of different true fields, unless allow_mixed.
void check_same_field(const std::vector<EpisodeSummary>& eps, bool allow_mixed);

/// The q-quantile of x with linear interpolation between order statistics (NaN when empty).
double quantile(std::vector<double> x, double q);
/// x sorted, without its floor(cut * n) lowest and floor(cut * n) highest values (cut in [0, 0.5];
/// empty when nothing is left).
std::vector<double> trimmed(std::vector<double> x, double cut);
/// The mean of trimmed(x, cut) (NaN when x is empty; the median when nothing is left): a mean
/// that a few failed episodes cannot dominate (cut = 0.1: the 10 % trimmed mean).
double trimmed_mean(std::vector<double> x, double cut);

/// The mean over episodes of e_M/sum|z| at each step k, over the episodes that reached k.
std::vector<double> mean_error_curve(const std::vector<const EpisodeSummary*>& eps);
/// How far a curve climbs above its running minimum: max over k of curve(k) - min_{j <= k} curve(j)
/// (0 for a curve that never rises), and the k where it does (-1 for an empty curve).
struct Rise {
  double rise = 0;
  int k = -1;
};
Rise rise_above_running_min(const std::vector<double>& curve);
/// The episode's +-2 sd coverage at step k (NaN without an uncertainty map at k).
double coverage_at(const EpisodeSummary& e, int k);

/// How well one episode identified theta and v with a method pair: its final combined estimate
/// (estimators.hpp) against the true parameters. An episode that never passed the gate counts
/// with what the reconstruction then uses: v = 0 and theta = 0.
struct IdentScore {
  bool identified = false;  ///< an accepted v
  double v_err = 0;         ///< |v_hat - v|
  double theta_err = 0;     ///< |theta_hat - theta| / theta
  int first_k = -1;         ///< step of the first accepted v (-1: never)
};
IdentScore ident_score(const EpisodeSummary& e, Method v_method, Method theta_method);

/// Medians, 90th percentiles and shares over episodes.
struct IdentStats {
  int n = 0;
  double identified = 0, v_med = 0, v_p90 = 0, v_within = 0, theta_med = 0, theta_p90 = 0, theta_within = 0;
  double first_k_med = -1;  ///< median over the identified episodes (-1: none)
};
IdentStats ident_stats(const std::vector<IdentScore>& s, double v_tol = 0.05, double theta_tol = 0.10);

/// The forecast error: z_hat_T (the reconstruction at the episode's last step T) propagated
/// `horizon` steps with the theta and v the episode used at T, against the truth at T + horizon:
/// sum |z - z_forecast| / sum |z| at T + horizon. The truth must continue the episode's field
/// (same grid, ts, theta, v and sum|z(k)| at k = 0 and T; InputError otherwise).
double forecast_error(const EpisodeSummary& e, const Frame& z_hat_T, const FieldSeries& truth, int horizon);

/// Writes the aggregate as HDF5 (schema "adfield.metrics") and/or CSV, atomically.
/// Per episode (same order): scores with the episode's own estimators and forecast errors (NaN
/// when not computed); the file also records the options and the inputs' field ids.
struct EpisodeScores {
  std::vector<IdentScore> ident;
  std::vector<double> forecast;
  int horizon = 0;
  std::string options;
};
void write_metrics_h5(const std::string& path, const Aggregate& a, const std::vector<EpisodeSummary>& eps,
                      const EpisodeScores& scores);
void write_metrics_csv(const std::string& path, const Aggregate& a);

}  // namespace adfield
