#pragma once
// dqn-train's hyper-parameters, grouped as in configs/dqn-*.toml and on the command line.
#include <cstdint>
#include <string>
#include <vector>

namespace adfield {

struct DqnConfig {
  std::string preset = "fast";
  long long total_steps = 100000;  ///< environment interactions (per restart)
  /// Independent runs with seeds seed, seed+1, ...: the network kept is the best greedy
  /// evaluation over all of them (evaluations share their starts).
  int restarts = 8;
  double lr = 2.5e-4;  ///< Adam learning rate
  double gamma = 0.99;
  int n_step = 1;  ///< n-step returns: y = sum_{i<n} gamma^i r_{t+i} + gamma^n max Q(s_{t+n})
  int batch = 64;
  int replay = 50000;      ///< replay buffer capacity
  int target_sync = 8000;  ///< steps between target-network syncs
  double eps_start = 1.0;
  double eps_end = 0.05;
  double eps_fraction = 0.3;   ///< fraction of total_steps over which epsilon falls linearly
  std::string loss = "huber";  ///< mse | huber
  bool double_dqn = true;
  bool dueling = false;        ///< dueling head (V + A - mean A), folded into a plain layer on export
  int train_every = 4;         ///< environment steps per gradient update
  int learning_starts = 2000;  ///< steps before the first update
  std::vector<int> hidden = {64, 64};
  double dropout = 0.0;       ///< dropout after each hidden layer, training only
  double reward_scale = 0.1;  ///< rewards are multiplied by this inside the learner
  double grad_clip = 10.0;    ///< max gradient norm (0: none)
  /// Treat reaching T_max as a time-out, not an end: its transition bootstraps (y = r + γ max Q)
  /// and leaves out the +R_max that every episode which does not leave receives (docs/dqn.md).
  bool timeout_bootstrap = true;
  int eval_every = 10000;       ///< steps between greedy evaluations; the best network is kept (0: keep the last)
  int eval_episodes = 100;      ///< evaluation episodes from fixed starts
  bool eval_masked = true;      ///< evaluate greedy over the moves that stay inside, as dqn-only runs
  int threads = 2;              ///< lanes of the learner (1 or 2 used; the results do not depend on it)
  std::string gemm = "onednn";  ///< onednn | aten: who multiplies the learner's matrices
  std::uint64_t seed = 3;

  /// The source's hyper-parameters ("thesis") or the measured faster default ("fast").
  static DqnConfig preset_named(const std::string& name);
  /// Throws ParameterError naming the first bad value.
  void validate() const;
  std::string to_toml() const;
};

}  // namespace adfield
