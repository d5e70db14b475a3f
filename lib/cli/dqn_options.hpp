#pragma once
// dqn-train's command line, declared once: the preset and the single values that override it, the
// environment, the outputs and the checkpoints (docs/cli.md), and what they resolve to.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "dqn/config.hpp"
#include "rl/env.hpp"

namespace adfield::cli {

class DqnTrainOptions {
 public:
  std::vector<std::string> fields;  ///< -f/--field, one or more
  std::string out, log, checkpoint, resume;
  long long checkpoint_every = 0;
  bool quiet = false;

  DqnTrainOptions() = default;
  DqnTrainOptions(const DqnTrainOptions&) = delete;  // the app holds references into it
  DqnTrainOptions& operator=(const DqnTrainOptions&) = delete;

  /// Declares every option of dqn-train on app, in the order --help lists them.
  void add(CLI::App& app);
  /// After parsing: the preset with the values given over it, validated (ParameterError,
  /// UsageError naming the option). It asks the app of add() which options were given: call it
  /// while that app lives.
  DqnConfig config() const;
  /// --log and --checkpoint default to OUT-log.h5 and OUT-ckpt.h5.
  void default_paths();
  /// The training environment: --sigma, --h and --episode-steps (episodes from a random frame;
  /// ParameterError when a field has fewer steps, named by its path), validated.
  EnvParams environment(const std::vector<int>& field_steps, const std::vector<std::string>& field_paths) const;
  /// --obs-scale, or the default scale (UsageError unless three positive numbers).
  ObsScale obs_scale() const;

 private:
  std::string preset_ = "fast", hidden_, loss_, obs_scale_;
  int episode_steps_ = -1;
  EnvParams env_;
  DqnConfig given_;  // what the single-value options write into
  std::vector<std::function<void(DqnConfig&)>> copy_;

  // An option that replaces a single value of the preset when given.
  template <typename T>
  CLI::Option* override_option(CLI::App& app, const std::string& name, T DqnConfig::*field, const std::string& help);
};

/// The bytes a checkpoint of cfg takes: the replay buffer (~36 bytes a transition) and five copies
/// of the parameters.
double checkpoint_bytes(const DqnConfig& cfg);
/// The bytes training holds besides its fields: the replay buffer (two observations, action,
/// reward, done: ~40 bytes a transition).
double replay_bytes(const DqnConfig& cfg);

}  // namespace adfield::cli
