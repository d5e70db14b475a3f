#pragma once
// A scan log replayed against an arena by scan-to-map ICP, odometry as the initial guess
// (icp-localize): one row per scan, the match quality over the log, and the localisation file
// (docs/hdf5.md, adfield.localization).
#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "hifi/scan_log.hpp"
#include "localization/icp.hpp"

namespace adfield {

struct Replay {
  // Per scan, in the log's order.
  std::vector<Pose2> pose, map_odom;
  std::vector<double> rmse, cov, constraint, fit_share;  ///< cov: 9 a scan (x, y, yaw), row-major
  std::vector<long long> status, fallback, iterations, inliers, points;
  // Per robot: the localised, odometry-only and (when the log has them) true poses.
  std::vector<std::vector<Pose2>> est, odo, truth;
  double seconds = 0;  ///< the replay's time
  long long fallbacks() const;
};

/// Replays every scan of log against arena; progress(done, n) every 5000 scans.
Replay replay_scan_log(const ScanLog& log, const Arena& arena, const IcpParams& ip,
                       const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The log's match quality, from what ICP saw alone (no true poses).
struct MatchQuality {
  double fit_median = NAN, fit_p5 = NAN, rmse_median = NAN, constraint_median = NAN;
  std::size_t poor_fit = 0, tried = 0;
};
MatchQuality match_quality(const Replay& r);

/// Writes the localisation file (atomically): the per-scan rows, the quality's figures and where
/// they came from (the log's path, the arena, the command line).
void write_localization(const std::string& path, const Replay& r, const MatchQuality& q, const ScanLog& log,
                        const std::string& log_path, const Arena& arena, const std::string& options);

}  // namespace adfield
