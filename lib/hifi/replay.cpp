#include "hifi/replay.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "episode/metrics.hpp"
#include "io/h5.hpp"
#include "localization/localizer.hpp"
#include "robots/lidar.hpp"

namespace adfield {

namespace {

constexpr const char* kLocalizationSchema = "adfield.localization";

/// The q-quantile of the finite values (the project's one definition, episode/metrics).
double finite_quantile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  return quantile(std::move(v), q);
}

}  // namespace

long long Replay::fallbacks() const {
  long long failed = 0;
  for (long long f : fallback) failed += f;
  return failed;
}

Replay replay_scan_log(const ScanLog& log, const Arena& arena, const IcpParams& ip,
                       const std::function<void(std::size_t, std::size_t)>& progress) {
  const ScanMatcher matcher(arena, ip);
  std::vector<Localizer> loc;
  for (const Pose2& p : log.initial) loc.emplace_back(matcher, p);
  const size_t n = log.scans();
  Replay out;
  out.pose.resize(n), out.map_odom.resize(n);
  out.rmse.resize(n), out.cov.resize(9 * n), out.constraint.resize(n), out.fit_share.resize(n);
  out.status.resize(n), out.fallback.resize(n), out.iterations.resize(n), out.inliers.resize(n), out.points.resize(n);
  out.est.resize(static_cast<size_t>(log.robots)), out.odo = out.est, out.truth = out.est;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    const size_t r = static_cast<size_t>(log.robot[i]);
    const Localized l =
        loc[r].update(scan_points(log.ranges_of(i), log.angle_min, log.angle_increment, log.range_min, log.range_max),
                      log.odometry[i]);
    out.pose[i] = l.pose;
    out.map_odom[i] = l.map_odom;
    out.status[i] = static_cast<long long>(l.icp.status);
    out.fallback[i] = l.fallback ? 1 : 0;
    out.iterations[i] = l.icp.iterations;
    out.inliers[i] = l.icp.inliers;
    out.points[i] = l.icp.points;
    // A poor fit converged: its residual and constraint say how poor.
    const bool matched = l.icp.usable || l.icp.status == IcpStatus::poor_fit;
    out.rmse[i] = matched ? l.icp.rmse : NAN;
    for (int j = 0; j < 9; ++j)
      out.cov[9 * i + static_cast<size_t>(j)] = l.icp.usable ? l.icp.covariance(j / 3, j % 3) : NAN;
    out.constraint[i] = matched ? l.icp.constraint : NAN;
    out.fit_share[i] = l.icp.points >= ip.min_points ? l.icp.fit_share : NAN;
    out.est[r].push_back(l.pose);
    out.odo[r].push_back(log.initial[r] * log.odometry[i]);
    if (!log.truth.empty()) out.truth[r].push_back(log.truth[i]);
    if ((i + 1) % 5000 == 0 && progress) progress(i + 1, n);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

MatchQuality match_quality(const Replay& r) {
  MatchQuality q;
  for (size_t i = 0; i < r.status.size(); ++i) {
    q.poor_fit += r.status[i] == static_cast<long long>(IcpStatus::poor_fit);
    q.tried += !std::isnan(r.fit_share[i]);
  }
  q.fit_median = finite_quantile(r.fit_share, 0.5);
  q.fit_p5 = finite_quantile(r.fit_share, 0.05);
  q.rmse_median = finite_quantile(r.rmse, 0.5);
  q.constraint_median = finite_quantile(r.constraint, 0.5);
  return q;
}

void write_localization(const std::string& path, const Replay& r, const MatchQuality& q, const ScanLog& log,
                        const std::string& log_path, const Arena& arena, const std::string& options) {
  io::OutFile out(path, kLocalizationSchema, 1, "icp-localize");
  H5::Group& root = out.root();
  io::set_attr(root, "scan_log", log_path);
  io::set_attr(root, "arena", arena.name());
  io::set_attr(root, "robots", log.robots);
  io::set_attr(root, "options", options);
  const hsize_t N = r.pose.size();
  io::write_doubles(root, "time", log.time.data(), {N}, "s");
  std::vector<long long> robot(log.robot.begin(), log.robot.end());
  io::write_ints(root, "robot", robot.data(), {N}, "robot index");
  write_poses(root, "pose", r.pose,
              "map -> laser (ICP's, or odometry through the last map -> odom where fallback = 1)");
  write_poses(root, "map_to_odom", r.map_odom);
  H5::DataSet st = io::write_ints(root, "status", r.status.data(), {N}, "ICP status");
  io::set_attr(st, "names", kIcpStatusNames);
  io::write_ints(root, "fallback", r.fallback.data(), {N}, "1: ICP failed, pose from odometry");
  io::write_ints(root, "iterations", r.iterations.data(), {N}, "Gauss-Newton steps");
  io::write_ints(root, "inliers", r.inliers.data(), {N}, "matched points");
  io::write_ints(root, "points", r.points.data(), {N}, "valid beams");
  io::write_doubles(root, "rmse", r.rmse.data(), {N}, "m (point-to-line residual; NaN on failure)");
  io::write_doubles(root, "covariance", r.cov.data(), {N, 3, 3}, "m^2, m rad, rad^2 (of x, y, yaw; NaN on failure)");
  io::write_doubles(root, "constraint", r.constraint.data(), {N},
                    "1: smallest eigenvalue of mean(n n^T) over the matched walls' normals (0: a corridor)");
  io::write_doubles(root, "fit_share", r.fit_share.data(), {N},
                    "share of the valid beams within --icp-fit-distance of a wall at the result (NaN: too few "
                    "beams to try)");
  io::set_attr(root, "fit_share_median", q.fit_median);
  io::set_attr(root, "rmse_median", q.rmse_median);
  io::set_attr(root, "constraint_median", q.constraint_median);
  io::set_attr(root, "poor_fit", static_cast<long long>(q.poor_fit));
  io::set_attr(root, "scans_per_second", static_cast<double>(N) / r.seconds);
  out.commit();
}

}  // namespace adfield
