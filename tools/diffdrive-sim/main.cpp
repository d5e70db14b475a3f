// diffdrive-sim: the planners of episode-run driving four simulated differential-drive robots with
// odometry, LiDAR and ICP localisation through an arena, in closed loop; writes the episode file
// (episode-run's schema plus the robots' poses) and a scan log that icp-localize replays.
#include <spdlog/spdlog.h>

#include <mutex>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/episode_file.hpp"
#include "episode_cli/episode_options.hpp"
#include "episode_cli/hifi_options.hpp"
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
  std::string field_path, out_path;
  EpisodeOptions o;
  EpisodeParams& p = o.p;
  HifiOptions h;
  const HifiParams& hp = h.hp;
  const std::string& log_path = h.log_path;
  app.add_option("-f,--field", field_path, "true field file (adfield-gen output)")->required();
  app.add_option("-o,--out", out_path, "output episode file (.h5)")->required();
  add_episode_options(app, o);
  add_hifi_options(app, h);
  cli::Limits limits;
  cli::add_limit_options(app, limits, "field and reconstruction frames, scans", "the episode files and scan logs");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("diffdrive-sim", o.quiet);
    io::install_interrupt_cleanup();
    resolve_episode_options(o);
    resolve_hifi_options(h);
    const Arena arena = h.arena_path.empty() ? default_arena() : read_arena_file(h.arena_path);
    // Each scan: its ranges in single precision, a time, a robot index and two poses.
    const int t_shape = p.steps < 0 ? static_cast<int>(io::field_file_shape(field_path).steps) : p.steps;
    const double scans = 4.0 * (1.0 + hp.ticks * static_cast<double>(t_shape));
    const double log_bytes = log_path.empty() ? 0.0 : scans * (4.0 * hp.lidar.beams + 8.0 * 8);
    check_episode_budget(o, field_path, out_path, limits, log_bytes, log_bytes, "scan logs");
    const io::FieldFile field = io::read_field_file(field_path);
    const std::vector<Cell> cells = arena_starts(o, field, field_path, arena, hp.robot.radius);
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
