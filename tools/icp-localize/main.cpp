// icp-localize: replay a scan log against an arena map with scan-to-map ICP; write the localised
// poses and, when the log holds true poses, print the errors of ICP and of odometry alone.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli/icp_options.hpp"
#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/metrics.hpp"
#include "hifi/scan_log.hpp"
#include "io/h5.hpp"
#include "localization/localizer.hpp"
#include "localization/trajectory_error.hpp"

using namespace adfield;

namespace {

constexpr const char* kLocalizationSchema = "adfield.localization";

void print_errors(const char* name, const TrajectoryError& e) {
  std::printf("%-9s %8d %10.4f %10.4f %10.3f %10.3f %10.4f %10.4f %10.3f\n", name, e.poses, e.position_rmse,
              e.position_max, e.heading_rmse * 180 / M_PI, e.heading_max * 180 / M_PI, e.ate, e.rpe_translation,
              e.rpe_rotation * 180 / M_PI);
}

/// The log's match quality, from what ICP saw alone (no true poses).
struct MatchQuality {
  double fit_median = NAN, fit_p5 = NAN, rmse_median = NAN, constraint_median = NAN;
  size_t poor_fit = 0, tried = 0;
};

/// The q-quantile of the finite values (the project's one definition, episode/metrics).
double finite_quantile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  return quantile(std::move(v), q);
}

MatchQuality match_quality(const std::vector<long long>& status, const std::vector<double>& fit,
                           const std::vector<double>& rmse, const std::vector<double>& constraint) {
  MatchQuality q;
  for (size_t i = 0; i < status.size(); ++i) {
    q.poor_fit += status[i] == static_cast<long long>(IcpStatus::poor_fit);
    q.tried += !std::isnan(fit[i]);
  }
  q.fit_median = finite_quantile(fit, 0.5);
  q.fit_p5 = finite_quantile(fit, 0.05);
  q.rmse_median = finite_quantile(rmse, 0.5);
  q.constraint_median = finite_quantile(constraint, 0.5);
  return q;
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
    const ScanMatcher matcher(arena, ip);
    std::vector<Localizer> loc;
    for (const Pose2& p : log.initial) loc.emplace_back(matcher, p);

    const size_t n = log.scans();
    std::vector<Pose2> pose(n), map_odom(n);
    std::vector<double> rmse(n), cov(9 * n), constraint(n), fit_share(n);
    std::vector<long long> status(n), fallback(n), iterations(n), inliers(n), points(n);
    std::vector<std::vector<Pose2>> est(static_cast<size_t>(log.robots)), odo(est), truth(est);
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < n; ++i) {
      const size_t r = static_cast<size_t>(log.robot[i]);
      const Localized l =
          loc[r].update(scan_points(log.ranges_of(i), log.angle_min, log.angle_increment, log.range_min, log.range_max),
                        log.odometry[i]);
      pose[i] = l.pose;
      map_odom[i] = l.map_odom;
      status[i] = static_cast<long long>(l.icp.status);
      fallback[i] = l.fallback ? 1 : 0;
      iterations[i] = l.icp.iterations;
      inliers[i] = l.icp.inliers;
      points[i] = l.icp.points;
      // A poor fit converged: its residual and constraint say how poor.
      const bool matched = l.icp.usable || l.icp.status == IcpStatus::poor_fit;
      rmse[i] = matched ? l.icp.rmse : NAN;
      for (int j = 0; j < 9; ++j)
        cov[9 * i + static_cast<size_t>(j)] = l.icp.usable ? l.icp.covariance(j / 3, j % 3) : NAN;
      constraint[i] = matched ? l.icp.constraint : NAN;
      fit_share[i] = l.icp.points >= ip.min_points ? l.icp.fit_share : NAN;
      est[r].push_back(l.pose);
      odo[r].push_back(log.initial[r] * log.odometry[i]);
      if (!log.truth.empty()) truth[r].push_back(log.truth[i]);
      if ((i + 1) % 5000 == 0) spdlog::info("{}/{} scans", i + 1, n);
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    long long failed = 0;
    for (long long f : fallback) failed += f;
    spdlog::info("{} scans in {:.2f} s ({:.0f} scans/s, one core); {} fell back to odometry", n, secs, n / secs,
                 failed);
    const MatchQuality q = match_quality(status, fit_share, rmse, constraint);
    report_quality(q, ip);

    io::OutFile out(out_path, kLocalizationSchema, 1, "icp-localize");
    H5::Group& root = out.root();
    io::set_attr(root, "scan_log", log_path);
    io::set_attr(root, "arena", arena.name());
    io::set_attr(root, "robots", log.robots);
    std::string options;
    for (int i = 0; i < argc; ++i) options += (i ? " " : "") + std::string(argv[i]);
    io::set_attr(root, "options", options);
    const hsize_t N = n;
    io::write_doubles(root, "time", log.time.data(), {N}, "s");
    std::vector<long long> robot(log.robot.begin(), log.robot.end());
    io::write_ints(root, "robot", robot.data(), {N}, "robot index");
    write_poses(root, "pose", pose,
                "map -> laser (ICP's, or odometry through the last map -> odom where fallback = 1)");
    write_poses(root, "map_to_odom", map_odom);
    H5::DataSet st = io::write_ints(root, "status", status.data(), {N}, "ICP status");
    io::set_attr(st, "names", kIcpStatusNames);
    io::write_ints(root, "fallback", fallback.data(), {N}, "1: ICP failed, pose from odometry");
    io::write_ints(root, "iterations", iterations.data(), {N}, "Gauss-Newton steps");
    io::write_ints(root, "inliers", inliers.data(), {N}, "matched points");
    io::write_ints(root, "points", points.data(), {N}, "valid beams");
    io::write_doubles(root, "rmse", rmse.data(), {N}, "m (point-to-line residual; NaN on failure)");
    io::write_doubles(root, "covariance", cov.data(), {N, 3, 3}, "m^2, m rad, rad^2 (of x, y, yaw; NaN on failure)");
    io::write_doubles(root, "constraint", constraint.data(), {N},
                      "1: smallest eigenvalue of mean(n n^T) over the matched walls' normals (0: a corridor)");
    io::write_doubles(root, "fit_share", fit_share.data(), {N},
                      "share of the valid beams within --icp-fit-distance of a wall at the result (NaN: too few "
                      "beams to try)");
    io::set_attr(root, "fit_share_median", q.fit_median);
    io::set_attr(root, "rmse_median", q.rmse_median);
    io::set_attr(root, "constraint_median", q.constraint_median);
    io::set_attr(root, "poor_fit", static_cast<long long>(q.poor_fit));
    io::set_attr(root, "scans_per_second", n / secs);
    out.commit();
    spdlog::info("wrote {}", out_path);

    if (!log.truth.empty()) {
      std::vector<TrajectoryError> ei, eo;
      for (size_t r = 0; r < est.size(); ++r) {
        if (est[r].empty()) continue;
        ei.push_back(trajectory_error(est[r], truth[r], lag));
        eo.push_back(trajectory_error(odo[r], truth[r], lag));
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
