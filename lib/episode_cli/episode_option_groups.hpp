#pragma once
// episode-run's and diffdrive-sim's options, one group of them per function, each in the order
// --help lists them (episode_options.cpp adds the general ones and calls these in turn).
#include <CLI/CLI.hpp>

#include "episode_cli/episode_options.hpp"

namespace adfield {

/// The window estimators, their gate, the identification schedule, the re-run thresholds.
void add_identification_options(CLI::App& app, EpisodeOptions& o);
/// The full planner's: the stationary-state detector, the identification phases, the destinations.
void add_dqn_planner_options(CLI::App& app, EpisodeOptions& o);
/// The reconstruction and the smoother's map: its solves, the empty-map test, the uncertainty.
void add_smoother_options(CLI::App& app, EpisodeOptions& o);
/// The smoother's marginal estimator of theta, v: its schedule, starts, checks, search and polish.
void add_marginal_options(CLI::App& app, EpisodeOptions& o);
/// The smoother's prior: its start, the marginal-likelihood fit, its bounds, when it is refitted.
void add_prior_options(CLI::App& app, EpisodeOptions& o);

}  // namespace adfield
