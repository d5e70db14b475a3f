#pragma once
// DQN training: the environment loop, replay buffer, n-step transitions, target syncs, greedy
// evaluations, restarts and checkpoints. The networks and their update are dqn/learner.hpp's
// (LibTorch/oneDNN). The header is torch-free so the tool and the tests compile quickly.
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dqn/config.hpp"
#include "rl/env.hpp"
#include "rl/mlp.hpp"

namespace adfield {

struct TrainLog {
  std::vector<long long> episode_end_step;
  std::vector<double> episode_return;  ///< unscaled, as the environment pays it
  std::vector<double> episode_eps;
  std::vector<long long> loss_step;
  std::vector<double> loss;
  std::vector<long long> eval_step;  ///< greedy evaluations: when, and their mean return
  std::vector<double> eval_return;
};

struct TrainProgress {
  long long step, total;
  long long episodes;
  double steps_per_s, mean_return, eps, eta_s;
};

class Trainer {
 public:
  Trainer(const DqnConfig& cfg, const EnvParams& env, std::vector<const FieldSeries*> fields, const ObsScale& scale);
  ~Trainer();

  /// Trains until total_steps or until stop is set (checked between episodes). Writes a
  /// checkpoint every checkpoint_every steps (at the next episode end) when a path is given.
  /// Returns true when training finished, false when stopped.
  bool run(const std::atomic<bool>& stop, long long checkpoint_every, const std::string& checkpoint_path,
           const std::function<void(const TrainProgress&)>& progress);
  void save_checkpoint(const std::string& path) const;
  /// Restores a checkpoint of the same configuration; InputError when it is corrupt or differs.
  void load_checkpoint(const std::string& path);

  /// The network to deploy: the best greedy evaluation so far when eval_every > 0 (and at least
  /// one evaluation ran), else the current one.
  Mlp export_mlp() const;
  /// Best evaluation mean return (NaN when none ran).
  double best_eval_return() const;
  const TrainLog& log() const;
  long long step() const;
  long long episodes() const;
  /// Mean return of the last n episodes (0 when none).
  double mean_return(int n = 100) const;

  /// n times: one action-selection forward and one full update (sample, target forward, loss,
  /// backward, Adam) on the current buffer, for bench/dqn; fills the buffer with random
  /// transitions first when it is too small.
  void bench_updates(int n);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The kernel set OpenBLAS runs ("" when libblas.so.3 is not OpenBLAS).
std::string blas_core();

void write_train_log(const std::string& path, const TrainLog& log, const DqnConfig& cfg, double seconds);

}  // namespace adfield
