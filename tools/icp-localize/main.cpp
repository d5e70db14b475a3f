// icp-localize: replay a scan log against an arena map with scan-to-map ICP; write the localised
// poses and, when the log holds true poses, print the errors of ICP and of odometry alone.
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>

#include "cli/icp_options.hpp"
#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "hifi/replay.hpp"
#include "io/h5.hpp"
#include "localization/trajectory_error.hpp"

using namespace adfield;

namespace {

void print_errors(const char* name, const TrajectoryError& e) {
  std::printf("%-9s %8d %10.4f %10.4f %10.3f %10.3f %10.4f %10.4f %10.3f\n", name, e.poses, e.position_rmse,
              e.position_max, e.heading_rmse * 180 / M_PI, e.heading_max * 180 / M_PI, e.ate, e.rpe_translation,
              e.rpe_rotation * 180 / M_PI);
}

void report_quality(const MatchQuality& q, const IcpParams& ip) {
  spdlog::info(
      "match quality: fit share (beams within {:g} m of a wall) median {:.3f}, 5th percentile {:.3f}; "
      "residual RMSE median {:.4f} m; constraint median {:.3f} (0 a corridor, 0.5 walls all round); {} poor_fit",
      ip.fit_distance, q.fit_median, q.fit_p5, q.rmse_median, q.constraint_median, q.poor_fit);
  if (q.tried > 0 && q.poor_fit * 10 > q.tried)
    spdlog::warn("{} of {} scans fit the map poorly (fit share below {:g}): is the arena the one this log saw?",
                 q.poor_fit, q.tried, ip.min_fit_share);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Replay a scan log (docs/hdf5.md, adfield.scanlog: diffdrive-sim's, or a real robot's converted as\n"
      "docs/hifi.md shows) against an arena with scan-to-map ICP, odometry as the initial guess. Writes the\n"
      "localised poses with ICP's status, iterations, inliers, residual and covariance per scan. When the log\n"
      "holds true poses, prints on stdout the position and heading errors (RMSE, max), ATE and RPE of ICP and of\n"
      "odometry alone."};
  cli::init_app(app, "icp-localize");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::string log_path, arena_path, out_path;
  int lag = 10;
  bool quiet = false;
  IcpParams ip;
  app.add_option("-l,--log", log_path, "scan log (.h5)")->required();
  app.add_option("--arena", arena_path, "arena file (configs/arena-*.toml; default: the arena stored in the log)");
  app.add_option("-o,--out", out_path, "output: localised poses (.h5)")->required();
  app.add_option("--rpe-lag", lag, "RPE between poses this many scans apart (per robot)")
      ->capture_default_str()
      ->check(cli::at_least(1));
  cli::add_icp_options(app, ip);
  app.add_flag("-q,--quiet", quiet, "no progress messages");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("icp-localize", quiet);
    io::install_interrupt_cleanup();
    ip.validate("options");
    const ScanLog log = read_scan_log(log_path);
    if (arena_path.empty() && log.arena_toml.empty()) throw UsageError(log_path + " holds no arena: give --arena FILE");
    const Arena arena =
        arena_path.empty() ? parse_arena(log.arena_toml, log_path + " (its arena)") : read_arena_file(arena_path);
    io::check_output_path(out_path);
    const Replay r =
        replay_scan_log(log, arena, ip, [](size_t done, size_t n) { spdlog::info("{}/{} scans", done, n); });
    const size_t n = log.scans();
    spdlog::info("{} scans in {:.2f} s ({:.0f} scans/s, one core); {} fell back to odometry", n, r.seconds,
                 n / r.seconds, r.fallbacks());
    const MatchQuality q = match_quality(r);
    report_quality(q, ip);
    std::string options;
    for (int i = 0; i < argc; ++i) options += (i ? " " : "") + std::string(argv[i]);
    write_localization(out_path, r, q, log, log_path, arena, options);
    spdlog::info("wrote {}", out_path);

    if (!log.truth.empty()) {
      std::vector<TrajectoryError> ei, eo;
      for (size_t i = 0; i < r.est.size(); ++i) {
        if (r.est[i].empty()) continue;
        ei.push_back(trajectory_error(r.est[i], r.truth[i], lag));
        eo.push_back(trajectory_error(r.odo[i], r.truth[i], lag));
      }
      std::printf("# %s: %zu scans of %d robots; RPE over %d scans\n", log_path.c_str(), n, log.robots, lag);
      std::printf("%-9s %8s %10s %10s %10s %10s %10s %10s %10s\n", "source", "poses", "pos_rmse_m", "pos_max_m",
                  "yaw_rmse_d", "yaw_max_d", "ate_m", "rpe_m", "rpe_deg");
      print_errors("icp", pool_errors(ei));
      print_errors("odometry", pool_errors(eo));
    }
    return 0;
  });
}
