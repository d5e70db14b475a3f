// diffdrive-sim: the planners of episode-run driving four simulated differential-drive robots with
// odometry, LiDAR and ICP localisation through an arena, in closed loop; writes the episode file
// (episode-run's schema plus the robots' poses) and a scan log that icp-localize replays.
#include <spdlog/spdlog.h>

#include <mutex>

#include "cli/icp_options.hpp"
#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/episode_file.hpp"
#include "episode_cli/episode_options.hpp"
#include "hifi/simulated_formation.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

int main(int argc, char** argv) {
  CLI::App app{
      "Run the formation's planner (the same options and config as episode-run) on four simulated\n"
      "differential-drive robots in an arena: go-to-goal control, drifting wheel odometry, a 2-D LiDAR and\n"
      "scan-to-map ICP. The field is sensed at the true positions; the filter, the map and the planner are fed\n"
      "the localised ones. Writes the episode file (docs/hdf5.md, with group robots) and, with --scan-log, every\n"
      "scan for icp-localize. With --starts N the outputs are numbered like episode-run's."};
  cli::init_app(app, "diffdrive-sim");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::string field_path, out_path, arena_path, log_path;
  EpisodeOptions o;
  EpisodeParams& p = o.p;
  HifiParams hp;
  app.add_option("-f,--field", field_path, "true field file (adfield-gen output)")->required();
  app.add_option("-o,--out", out_path, "output episode file (.h5)")->required();
  add_episode_options(app, o);
  app.add_option("--arena", arena_path, "arena file (configs/arena-*.toml; default: the built-in arena-default)")
      ->group("high fidelity");
  app.add_option("--scan-log", log_path, "also write every scan, the odometry and the true poses here (.h5)")
      ->group("high fidelity");
  app.add_option("--ticks", hp.ticks, "control ticks (one LiDAR scan per robot each) per decision step")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_flag("--dead-reckoning", hp.dead_reckoning,
               "steer and feed the episode by odometry alone (no ICP), to compare")
      ->group("high fidelity");
  std::string alphas = "0.002,0.002,0.002,0.002", scales = "1.004,0.996", lidar_range = "0.1,6";
  app.add_option("--odometry-alpha", alphas,
                 "alpha1..alpha4: sd(rot1) = sqrt(a1 rot1^2 + a2 trans^2), sd(trans) = sqrt(a3 trans^2 + a4 (rot1^2 + "
                 "rot2^2)), sd(rot2) likewise (Probabilistic Robotics, table 5.6)")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--wheel-scale", scales, "LEFT,RIGHT: assumed / true wheel radius (systematic odometry error)")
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
  app.add_option("--lidar-range", lidar_range, "MIN,MAX in m")->capture_default_str()->group("high fidelity");
  app.add_option("--lidar-rate", hp.lidar.rate, "Hz (a tick lasts 1 / rate)")
      ->capture_default_str()
      ->group("high fidelity");
  app.add_option("--lidar-range-sd", hp.lidar.range_sd, "m, Gaussian range noise")
      ->capture_default_str()
      ->group("high fidelity");
  bool no_occlusion = false;
  app.add_flag("--no-robot-occlusion", no_occlusion, "the other robots do not stop the LiDAR's beams")
      ->group("high fidelity");
  app.add_option("--wall-error", hp.wall_error,
                 "m: the real walls' vertices are off the map's by N(0, this) per axis (the LiDAR sees them, ICP "
                 "matches the map)")
      ->capture_default_str()
      ->group("high fidelity");
  cli::add_icp_options(app, hp.icp);
  cli::Limits limits;
  cli::add_limit_options(app, limits, "field and reconstruction frames, scans", "the episode files and scan logs");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("diffdrive-sim", o.quiet);
    io::install_interrupt_cleanup();
    resolve_episode_options(o);
    const std::vector<double> a = cli::parse_numbers("--odometry-alpha", alphas, "four numbers A1,A2,A3,A4");
    if (a.size() != 4) throw UsageError("--odometry-alpha: expected four numbers A1,A2,A3,A4 (got '" + alphas + "')");
    hp.odometry.alpha1 = a[0], hp.odometry.alpha2 = a[1], hp.odometry.alpha3 = a[2], hp.odometry.alpha4 = a[3];
    cli::parse_pair("--wheel-scale", scales, hp.odometry.left_scale, hp.odometry.right_scale);
    cli::parse_pair("--lidar-range", lidar_range, hp.lidar.range_min, hp.lidar.range_max);
    hp.robot_occlusion = !no_occlusion;
    hp.validate("options");
    const Arena arena = arena_path.empty() ? default_arena() : read_arena_file(arena_path);
    // Each scan: its ranges in single precision, a time, a robot index and two poses.
    const int t_shape = p.steps < 0 ? static_cast<int>(io::field_file_shape(field_path).steps) : p.steps;
    const double scans = 4.0 * (1.0 + hp.ticks * static_cast<double>(t_shape));
    const double log_bytes = log_path.empty() ? 0.0 : scans * (4.0 * hp.lidar.beams + 8.0 * 8);
    check_episode_budget(o, field_path, out_path, limits, log_bytes, log_bytes, "scan logs");
    const io::FieldFile field = io::read_field_file(field_path);
    std::vector<Cell> cells = episode_starts(o, field, field_path);
    auto blocked = [&](Cell c) { return formation_blocked(arena, p.formation, hp.robot.radius, c); };
    if (o.o_start->count()) {
      // Refuse a start inside a wall before any work.
      const std::string why = blocked(cells[0]);
      if (!why.empty()) throw ParameterError("--start " + o.start_text + ": " + why);
    } else {
      // Random starts: episode-run's sequence, skipping those that put a robot in a wall (the
      // same starts as episode-run's where the arena leaves the whole field free).
      const std::vector<Cell> pool = random_starts(field.grid, p.formation, 50 * o.starts, o.seed);
      cells.clear();
      for (size_t i = 0; i < pool.size() && static_cast<int>(cells.size()) < o.starts; ++i)
        if (blocked(pool[i]).empty()) cells.push_back(pool[i]);
      if (static_cast<int>(cells.size()) < o.starts)
        throw ParameterError("--starts " + std::to_string(o.starts) + ": only " + std::to_string(cells.size()) +
                             " of " + std::to_string(pool.size()) + " random starts keep every robot clear of " +
                             arena.name() + "'s walls");
    }
    const int n = static_cast<int>(cells.size());
    io::check_output_path(numbered_path(out_path, 0, n));
    if (!log_path.empty()) io::check_output_path(numbered_path(log_path, 0, n));
    const std::vector<int> idx = episode_indices(o, n);

    EpisodeMeta meta = episode_meta(field);
    meta.tool = "diffdrive-sim";
    meta.field_path = field_path;
    meta.field_id = io::field_id(field);
    meta.arena = arena.name();
    meta.cell_m = arena.cell();
    meta.ticks_per_step = hp.ticks;
    meta.tick_s = hp.tick_s();
    meta.status_names = std::string(kIcpStatusNames) + "; -1 dead reckoning";
    meta.options = recorded_command(argc, argv);
    const int t_max = p.steps < 0 ? field.steps : p.steps;
    std::mutex mu;

    run_episodes(static_cast<int>(idx.size()), o.threads, [&](int j) {
      const int i = idx[static_cast<size_t>(j)];
      const std::uint64_t s = derive_seed(o.seed, static_cast<std::uint64_t>(i));
      std::unique_ptr<Planner> pl = make_episode_planner(o, s);
      ScanLog log;
      SimulatedFormation sim(arena, p.formation, hp, derive_seed(s, 7), log_path.empty() ? nullptr : &log);
      if (n == 1)
        sim.set_progress([&](int k, const HifiStats& st) {
          if (k % 50 != 0) return;
          std::lock_guard<std::mutex> lock(mu);
          spdlog::info("step {}/{}: {} scans, {} ICP failures, ICP {:.2f} s", k, t_max, st.scans, st.icp_failures,
                       st.seconds_icp);
        });
      const EpisodeRecord rec = run_episode(field, p, *pl, cells[static_cast<size_t>(i)], s, &sim);
      write_episode_file(numbered_path(out_path, i, n), rec, p, meta);
      if (!log_path.empty()) write_scan_log(numbered_path(log_path, i, n), log, "diffdrive-sim", meta.options);
      const HifiStats& st = sim.stats();
      std::lock_guard<std::mutex> lock(mu);
      spdlog::info(
          "episode {}: {} steps ({}), {} scans, {} ICP failures ({} poor_fit), lowest fit share {:.2f}, largest goal "
          "miss {:.3f} m",
          i, rec.steps(), rec.end_reason, st.scans, st.icp_failures, st.poor_fit, st.lowest_fit_share,
          st.max_goal_miss);
    });
    if (n == 1)
      spdlog::info("wrote {}{}", out_path, log_path.empty() ? "" : " and " + log_path);
    else
      spdlog::info("wrote {} ... {}", numbered_path(out_path, idx.front(), n), numbered_path(out_path, idx.back(), n));
    return 0;
  });
}
