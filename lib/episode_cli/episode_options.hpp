#pragma once
// The options every episode tool shares (episode-run, diffdrive-sim): the planner, sensing,
// estimation, the dqn planner's and the reconstruction's settings, and the starts. One
// declaration, so that the same config file drives the low- and the high-fidelity loop.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cli/tool.hpp"
#include "episode/episode.hpp"
#include "io/field_file.hpp"
#include "planning/full_planner.hpp"
#include "rl/mlp.hpp"

namespace adfield {

struct EpisodeOptions {
  EpisodeParams p;
  FullPlannerParams fp;
  std::string planner, weights_path, start_text, view_scope = "estimate";
  // Empty: the default for the reconstruction (marginal and uncertainty with the smoother,
  // spacetime and toward with insert).
  std::string v_estimator, theta_estimator, destination_rule;
  std::string recon_name = recon_method_name(ReconMethod::smoother);
  std::string marginal_schedule_name = adfield::marginal_schedule_name(MarginalSchedule::unidentified),
              marginal_at_end_name = adfield::marginal_schedule_name(MarginalSchedule::always),
              marginal_search_name = adfield::marginal_search_name(MarginalSearch::newton),
              unidentified_memory_name = "auto";
  bool unmasked = false, fixed_prior = false, no_param_uncertainty = false, no_empty_test = false, signed_field = false,
       no_model_error = false, no_memory = false, no_marginal_starts = false, anisotropic = false,
       no_settled_search = false, polish_full_stencil = false, no_mirror_check = false;
  int starts = 0;
  std::uint64_t seed = 1;
  int threads = 2;        ///< episodes run in parallel
  bool quiet = false;     ///< no progress messages
  std::string only_text;  ///< --only FIRST-LAST: the part of the --starts run this process writes
  CLI::Option* o_start = nullptr;
  CLI::Option* o_starts = nullptr;
  CLI::Option* o_destination_distance = nullptr;
  CLI::Option* o_rerun_dv = nullptr;
  CLI::Option* o_rerun_dtheta = nullptr;
  CLI::Option* o_only = nullptr;
  // Filled by resolve_episode_options:
  Mlp net;
  Grid weights_grid;
};

/// Declares the shared options on app (--threads and -q among them).
void add_episode_options(CLI::App& app, EpisodeOptions& o);
/// After parsing: names to enums, defaults that depend on the reconstruction, the weights read,
/// everything validated (UsageError / ParameterError / InputError naming the option or file).
void resolve_episode_options(EpisodeOptions& o);
/// Checks the options against the field (the weights' grid, the dqn planner's windows and
/// distances) and returns the starts (--start or --starts N); throws naming the option.
std::vector<Cell> episode_starts(const EpisodeOptions& o, const io::FieldFile& field, const std::string& field_path);
/// A new planner for episode i (its seed derived from --seed).
std::unique_ptr<Planner> make_episode_planner(const EpisodeOptions& o, std::uint64_t seed);
/// Refuses a run above --max-memory-gib / --max-output-gib before any work: the field read
/// whole, each running episode's frames and the smoother's factor, the saved frames; plus
/// extra_memory per running episode and extra_output per episode (extra_what names them).
void check_episode_budget(const EpisodeOptions& o, const std::string& field_path, const std::string& out_path,
                          const cli::Limits& limits, double extra_memory = 0, double extra_output = 0,
                          const std::string& extra_what = "");
/// Episode i of n's output: OUT.h5 itself when n = 1, else OUT-007.h5 for i = 7.
std::string numbered_path(const std::string& out, int i, int n);
/// The indices of the episodes this process runs out of n: 0..n-1, or --only FIRST-LAST
/// (inclusive, within 0..n-1; throws UsageError otherwise).
std::vector<int> episode_indices(const EpisodeOptions& o, int n);
/// The command line as the episode files record it (argv joined by spaces), without --only: a
/// file written by a block of the run (--only A-B) is then byte for byte the one the whole run
/// writes, which is what lets the Slurm engine split a cell into array tasks.
std::string recorded_command(int argc, char** argv);
/// Runs job(i) for i in 0..n-1 on `threads` threads, logging progress every 10 (when n > 1); the
/// first exception of any type stops the rest and is rethrown as an adfield::Error
/// (current_error: std::bad_alloc becomes status 4, anything foreign an internal error, 1).
void run_episodes(int n, int threads, const std::function<void(int)>& job);

}  // namespace adfield
