#pragma once
// A plain forward pass of the trained Q network (Eigen, no LibTorch): Linear-ReLU layers with a
// linear output of 9 action values. Loaded from a weights file (docs/hdf5.md).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "rl/env.hpp"

namespace adfield {

struct Mlp {
  std::vector<Eigen::MatrixXf> weight;  ///< layer l: [out][in]
  std::vector<Eigen::VectorXf> bias;
  ObsScale scale;

  int inputs() const { return weight.empty() ? 0 : static_cast<int>(weight.front().cols()); }
  int outputs() const { return weight.empty() ? 0 : static_cast<int>(weight.back().rows()); }
  Eigen::VectorXf q(const Obs& obs) const;
  /// argmax of q (lowest index on ties).
  int greedy(const Obs& obs) const;
};

/// What a weights file holds besides the layers.
struct WeightsMeta {
  std::string preset;
  std::string config_toml;  ///< all hyper-parameters
  std::string fields;       ///< newline-separated field names and paths trained on
  long long seed = 0;
  long long steps = 0;  ///< environment interactions trained
  long long episodes = 0;
  double final_mean_return = 0.0;  ///< mean return of the last 100 training episodes
  Grid grid;                       ///< grid of the training fields
};

inline constexpr const char* kWeightsSchema = "adfield.weights";

void write_weights_file(const std::string& path, const Mlp& net, const WeightsMeta& meta, const std::string& tool);
/// Reads and checks a weights file: schema, layer shapes chaining 3 -> ... -> 9, finite values.
Mlp read_weights_file(const std::string& path, WeightsMeta* meta = nullptr);

}  // namespace adfield
