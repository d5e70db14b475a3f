#pragma once
// Episode files (schema "adfield.episode", layout in docs/hdf5.md).
#include <cmath>
#include <string>
#include <vector>

#include "episode/episode.hpp"
#include "io/field_file.hpp"

namespace adfield {

inline constexpr const char* kEpisodeSchema = "adfield.episode";
inline constexpr int kEpisodeSchemaVersion = 2;

/// What produced an episode, stored as root attributes.
struct EpisodeMeta {
  std::string tool = "episode-run";
  std::string field_path;
  std::string field_name;
  std::string field_id;  ///< identifies the true field (io::field_id)
  FieldParams field_params;
  Grid grid;
  double ts = 0.1;
  std::string options;  ///< the command line / options that produced it, as text
  // High fidelity (group robots, written when the record has robot poses):
  std::string arena;         ///< the arena's name
  double cell_m = 0;         ///< metres per field cell
  int ticks_per_step = 0;    ///< control ticks per decision step
  double tick_s = 0;         ///< seconds per tick
  std::string status_names;  ///< the localiser's status codes
};

/// The meta of an episode on field: its name, parameters, grid and ts (the rest left as set).
EpisodeMeta episode_meta(const FieldSeries& field);

void write_episode_file(const std::string& path, const EpisodeRecord& rec, const EpisodeParams& params,
                        const EpisodeMeta& meta);

/// What recon-eval needs from an episode file.
struct EpisodeSummary {
  std::string path, planner, field_name, field_id, end_reason;
  std::string tool = "episode-run";  ///< what wrote it (diffdrive-sim: high fidelity)
  Cell start;
  int steps = 0;
  double true_theta = 0;
  Vec2 true_v = Vec2::Zero();
  std::vector<double> e_map, e_map_norm;
  double theta_source = 0, theta_joint = 0, theta_used = 0;
  Vec2 v_joint = Vec2::Zero(), v_used = Vec2::Zero();
  int identified_at = -1;
  double episode_return = 0;
  std::vector<double> field_mass;  ///< sum |z(k)| of the true field
  int rows = 0, cols = 0;
  double dx = 0, ts = 0;
  bool known_params = false;
  // Schema version 2 (empty / defaults for version 1 files):
  Method v_estimator = Method::spacetime, theta_estimator = Method::spacetime;
  std::vector<WindowEstimate> estimates;  ///< method, made_at, window, theta, v, accepted
  bool has_recon_final = false;
  // Since the smoother: the reconstruction method, RMSE per step, the final step's calibration.
  std::string recon = "insert";
  std::vector<double> rmse;
  double coverage2 = NAN, nlpd = NAN;    ///< NaN: no uncertainty map at the last step
  std::vector<long long> uncertainty_k;  ///< steps with an uncertainty map (empty for insert)
  std::vector<double> coverage2_k;       ///< the +-2 sd coverage at those steps
};

/// Reads and checks an episode file (versions 1 and 2); InputError names the file and the problem.
EpisodeSummary read_episode_summary(const std::string& path);
/// The reconstruction at the episode's last step (dataset recon_final, version 2).
Frame read_final_reconstruction(const std::string& path);

}  // namespace adfield
