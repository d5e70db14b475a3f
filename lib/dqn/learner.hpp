#pragma once
// The DQN learner: online and target Q networks (3 -> hidden... -> 9, ReLU, inverted dropout after
// each hidden layer while training), one full update per call (target values, loss, backward, Adam).
//
// Written by hand rather than with torch::nn + autograd + torch::optim (docs/dqn.md, "Speed"):
// every buffer is allocated once; parameters, gradients and Adam moments are flat arrays (one
// fused, vectorised Adam pass); dropout factors come from a fast generator; the GEMMs go to oneDNN
// (or ATen); and the independent GEMMs of an update (online and target forward; a layer's weight
// and input gradients) run on two lanes at once.
// tests/dqn/test_learner.cpp checks the gradients against autograd and the step against
// torch::optim::Adam. The header is torch-free.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dqn/kernels.hpp"  // GemmBackend

namespace adfield {

struct LearnerOptions {
  std::vector<int> hidden = {128, 128, 128};
  double lr = 2.5e-4;
  double dropout = 0.0;
  double grad_clip = 0.0;  ///< max global gradient norm (0: none)
  bool huber = false;      ///< smooth L1 (beta 1) instead of MSE, both averaged over the batch
  bool double_dqn = false;
  /// Dueling head (Wang et al. 2016) on the last hidden layer: outputs V and A_0..A_8, Q_a = V +
  /// A_a - mean(A). Linear, so plain_layers() folds it into an ordinary 9-output layer.
  bool dueling = false;
  int batch = 64;
  int lanes = 1;  ///< 1 or 2 concurrent lanes; results do not depend on it
  GemmBackend gemm = GemmBackend::onednn;
};

/// One batch of transitions, row-major: s, s2 [batch][3]; a, r, disc [batch]. The target is
/// y = r + disc * Q_target(s2, a*): r is the (scaled, possibly n-step) return, disc the discount of
/// the bootstrap (gamma^n, 0 after a terminal state).
struct Batch {
  const float* s;
  const float* s2;
  const long long* a;
  const float* r;
  const float* disc;
};

class QLearner {
 public:
  /// Layers initialised as PyTorch's nn.Linear does (weights and biases uniform in
  /// +-1/sqrt(fan_in)) from the seed; the target network starts as a copy.
  QLearner(const LearnerOptions& opt, std::uint64_t seed);
  ~QLearner();
  QLearner(const QLearner&) = delete;
  QLearner& operator=(const QLearner&) = delete;

  /// Layer widths 3, hidden..., 9 (10 with the dueling head: V, then A_0..A_8).
  const std::vector<int>& dims() const;
  /// Offsets of layer l's weight ([out][in], row-major) and bias in the flat parameter arrays.
  std::size_t weight_offset(int l) const;
  std::size_t bias_offset(int l) const;

  /// The layers (weight [out][in] row-major, bias) of the plain network with the same Q values:
  /// the parameters as they are, with a dueling head folded into 9 outputs.
  std::vector<std::pair<std::vector<float>, std::vector<float>>> plain_layers(const std::vector<float>& flat) const;

  /// One update on the batch; returns the loss (before the step).
  double update(const Batch& b);
  /// Greedy action of the online network in evaluation mode (lowest index on ties).
  int greedy(const float x[3]);
  /// Q values of the online network in evaluation mode for n rows of x.
  std::vector<float> q_values(const float* x, int n);
  void sync_target();

  // State, for checkpoints, export and tests. Parameters are flat (see weight_offset).
  const std::vector<float>& online() const;
  const std::vector<float>& target() const;
  const std::vector<float>& adam_m() const;
  const std::vector<float>& adam_v() const;
  long long adam_steps() const;
  /// Replaces the whole state; std::invalid_argument when a size differs.
  void set_state(const std::vector<float>& online, const std::vector<float>& target, const std::vector<float>& m,
                 const std::vector<float>& v, long long adam_steps);
  std::string rng_state() const;
  /// std::invalid_argument when the text is not a state of this generator.
  void set_rng_state(const std::string& s);

  // The last update's internals, for tests: the gradient after clipping, its norm before, and
  // each hidden layer's dropout multipliers [batch][width] (0 or 1/(1-p); 1 without dropout).
  const std::vector<float>& last_grad() const;
  double last_grad_norm() const;
  const std::vector<std::vector<float>>& last_dropout() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace adfield
