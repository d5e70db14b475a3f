#pragma once
// recon-eval's text report (everything but the comparison table): one row per episode file, then
// per planner group the mapping error, the map along the episode and its calibration, and the
// identification scores. Each piece is returned as text, so a test can read what a user sees.
#include <map>
#include <string>
#include <vector>

#include "episode/episode_file.hpp"
#include "episode/metrics.hpp"

namespace adfield {

/// One planner group's episodes and sums for the summary tables.
struct PlannerGroup {
  int n = 0;
  double e = 0, en = 0, te = 0, ve = 0, ret = 0, fc = 0, rmse = 0;  ///< sums of the final errors, return, forecast
  std::vector<IdentScore> ident;
  std::vector<const EpisodeSummary*> eps;
};
using PlannerGroups = std::map<std::string, PlannerGroup>;

/// The group an episode is reported in: a planner's episodes with the default reconstruction (the
/// smoother) carry its plain name; the source's (insert) ones are PLANNER/insert, and
/// high-fidelity ones (diffdrive-sim) get /hifi after that.
std::string planner_group(const EpisodeSummary& e);

/// The episodes by group, with their scores (scores.ident one per episode; scores.forecast one per
/// episode or empty). The groups point into eps.
PlannerGroups group_by_planner(const std::vector<EpisodeSummary>& eps, const EpisodeScores& scores);

/// The header and one row per episode: file, planner, field, start, steps, final e_M and e_M/sum|z|,
/// the theta and v used and their errors.
std::string episode_rows(const std::vector<EpisodeSummary>& eps);
/// Per group: the mean final e_M, e_M/sum|z|, theta and v errors and return (and forecast error
/// when computed).
std::string planner_table(const PlannerGroups& groups, bool with_forecast);
/// Per group: how often and how far the map is worse than the empty one before the end, the +-2 sd
/// coverage at k = 100, 200 and the last step, and the NLPD at the last step three ways (a few
/// failed identifications dominate the mean).
std::string calibration_table(const PlannerGroups& groups);
/// Per group, the identification scores of the episodes' own estimators; with by_estimator also
/// of every estimator.
std::string identification_tables(const PlannerGroups& groups, bool by_estimator);

/// The mean over episodes of the final e_M (normalized: of e_M/sum|z|).
double mean_final_error(const std::vector<EpisodeSummary>& eps, bool normalized);

}  // namespace adfield
