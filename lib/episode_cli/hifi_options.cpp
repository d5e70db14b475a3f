#include "episode_cli/hifi_options.hpp"

#include "cli/icp_options.hpp"
#include "cli/tool.hpp"
#include "common/errors.hpp"

namespace adfield {

void add_hifi_options(CLI::App& app, HifiOptions& h) {
  HifiParams& hp = h.hp;
  app.add_option("--arena", h.arena_path, "arena file (configs/arena-*.toml; default: the built-in arena-default)")
      ->group("high fidelity");
  app.add_option("--scan-log", h.log_path, "also write every scan, the odometry and the true poses here (.h5)")
      ->group("high fidelity");
  app.add_option("--ticks", hp.ticks, "control ticks (one LiDAR scan per robot each) per decision step")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_flag("--dead-reckoning", hp.dead_reckoning,
               "steer and feed the episode by odometry alone (no ICP), to compare")
      ->group("high fidelity");
  app.add_option("--odometry-alpha", h.alphas,
                 "alpha1..alpha4: sd(rot1) = sqrt(a1 rot1^2 + a2 trans^2), sd(trans) = sqrt(a3 trans^2 + a4 (rot1^2 + "
                 "rot2^2)), sd(rot2) likewise (Probabilistic Robotics, table 5.6)")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--wheel-scale", h.scales, "LEFT,RIGHT: assumed / true wheel radius (systematic odometry error)")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--max-wheel-speed", hp.robot.max_wheel_speed, "rad/s")->capture_default_str()->group("high fidelity");
  app.add_option("--max-wheel-accel", hp.robot.max_wheel_accel, "rad/s^2")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--goal-tolerance", hp.control.position_tolerance, "m: a robot at its goal within this")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--turn-threshold", hp.control.turn_threshold,
                 "rad: turn in place while the heading error exceeds this")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--lidar-beams", hp.lidar.beams, "beams over 360 degrees")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--lidar-range", h.lidar_range, "MIN,MAX in m")->capture_default_str()->group("high fidelity");
  app.add_option("--lidar-rate", hp.lidar.rate, "Hz (a tick lasts 1 / rate)")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--lidar-range-sd", hp.lidar.range_sd, "m, Gaussian range noise")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_flag("--no-robot-occlusion", h.no_occlusion, "the other robots do not stop the LiDAR's beams")
      ->group("high fidelity");
  app.add_option("--wall-error", hp.wall_error,
                 "m: the real walls' vertices are off the map's by N(0, this) per axis (the LiDAR sees them, ICP "
                 "matches the map)")
      ->capture_default_str()
      ->group("high fidelity");
  cli::add_icp_options(app, hp.icp);
}

void resolve_hifi_options(HifiOptions& h) {
  HifiParams& hp = h.hp;
  const std::vector<double> a = cli::parse_numbers("--odometry-alpha", h.alphas, "four numbers A1,A2,A3,A4");
  if (a.size() != 4) throw UsageError("--odometry-alpha: expected four numbers A1,A2,A3,A4 (got '" + h.alphas + "')");
  hp.odometry.alpha1 = a[0], hp.odometry.alpha2 = a[1], hp.odometry.alpha3 = a[2], hp.odometry.alpha4 = a[3];
  cli::parse_pair("--wheel-scale", h.scales, hp.odometry.left_scale, hp.odometry.right_scale);
  cli::parse_pair("--lidar-range", h.lidar_range, hp.lidar.range_min, hp.lidar.range_max);
  hp.robot_occlusion = !h.no_occlusion;
  hp.validate("options");
}

std::vector<Cell> arena_starts(const EpisodeOptions& o, const io::FieldFile& field, const std::string& field_path,
                               const Arena& arena, double clearance) {
  const FormationParams& f = o.p.formation;
  std::vector<Cell> cells = episode_starts(o, field, field_path);
  if (o.o_start->count()) {
    // Refuse a start inside a wall before any work.
    const std::string why = formation_blocked(arena, f, clearance, cells[0]);
    if (!why.empty()) throw ParameterError("--start " + o.start_text + ": " + why);
    return cells;
  }
  const std::vector<Cell> pool = random_starts(field.grid, f, 50 * o.starts, o.seed);
  cells.clear();
  for (size_t i = 0; i < pool.size() && static_cast<int>(cells.size()) < o.starts; ++i)
    if (formation_blocked(arena, f, clearance, pool[i]).empty()) cells.push_back(pool[i]);
  if (static_cast<int>(cells.size()) < o.starts)
    throw ParameterError("--starts " + std::to_string(o.starts) + ": only " + std::to_string(cells.size()) + " of " +
                         std::to_string(pool.size()) + " random starts keep every robot clear of " + arena.name() +
                         "'s walls");
  return cells;
}

}  // namespace adfield
