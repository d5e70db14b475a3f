#pragma once
// The DQN training environment (DESIGN "Training"): episodes on one of several fields, start at a
// random centre, observation [z_c, dz/dx, dz/dy] from the cooperative filter (never the position
// or the time), 9 actions, reward a * sum_Gamma z, -R_max and the end when a robot would leave,
// +R_max at T_max.
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "estimation/kalman.hpp"
#include "field/series.hpp"
#include "sensing/formation.hpp"

namespace adfield {

/// Observation scaling applied before the network; stored with the weights so inference matches.
struct ObsScale {
  std::array<float, 3> scale{0.1f, 1.0f, 1.0f};  ///< obs = scale * [z_c, dz/dx, dz/dy]
};

struct EnvParams {
  FormationParams formation;
  FilterParams filter;
  double sigma = 0.1;      ///< measurement noise std
  double reward_a = 0.01;  ///< reward per step a * sum over the view scope of z
  double r_max = 1000.0;   ///< -R_max on leaving, +R_max at T_max
  int steps = -1;          ///< T_max; -1: each field's steps
  /// With steps > 0: each episode starts at a random frame k0 in [0, field steps - steps] and ends
  /// at k0 + steps (training on shorter windows of the fields; the observation never holds k).
  bool random_start_frame = false;

  void validate(const char* where) const;
  /// Every setting as text (checkpoints compare it on resume).
  std::string describe() const;
};

using Obs = std::array<float, 3>;

struct StepResult {
  Obs obs;
  double reward;
  bool done;
  bool left;  ///< the episode ended because a robot would leave
};

class FormationEnv {
 public:
  /// The fields must share one grid (InputError otherwise, naming them).
  FormationEnv(std::vector<const FieldSeries*> fields, const EnvParams& params, const ObsScale& scale,
               std::uint64_t seed);
  Obs reset();
  StepResult step(int action);
  int k() const { return k_; }
  Cell centre() const { return centre_; }
  const Grid& grid() const { return fields_.front()->grid; }

  /// Generator states as text, for checkpoints taken between episodes; restoring them continues
  /// the same sequence of starts and noise.
  std::string rng_state() const;
  void set_rng_state(const std::string& s);

 private:
  Obs observe();

  std::vector<const FieldSeries*> fields_;
  EnvParams params_;
  ObsScale scale_;
  std::mt19937_64 rng_;
  const FieldSeries* field_ = nullptr;
  CooperativeKF kf_;
  Sensor sensor_;
  Cell centre_;
  int k_ = 0, T_ = 0;
};

/// Applies the scale to a filter state.
Obs make_obs(const CooperativeKF& kf, const ObsScale& s);

}  // namespace adfield
