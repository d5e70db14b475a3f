#pragma once
// One robot's localisation: scan-to-map ICP from the odometry's guess, and the map -> odom
// transform that carries it between scans and through failures.
//   guess     = map->odom * odom->laser          (the last correction applied to the odometry)
//   usable   : map->laser from ICP (converged, or its best iterate at the cap when that fits the
//              map); map->odom = map->laser * (odom->laser)^-1  (the source's eq. 33)
//   failed   : map->laser = map->odom * odom->laser (odometry alone since the last good match), flagged
#include <vector>

#include "localization/icp.hpp"

namespace adfield {

struct Localized {
  Pose2 pose;      ///< map -> laser
  Pose2 map_odom;  ///< map -> odom after this scan
  IcpResult icp;
  bool fallback = false;  ///< ICP failed: pose is the odometry's, through the last map -> odom
};

class Localizer {
 public:
  Localizer(const ScanMatcher& matcher, const Pose2& initial_map_odom) : m_(matcher), map_odom_(initial_map_odom) {}
  /// points: the scan's valid end points in the laser frame; odom: odom -> laser at the scan.
  Localized update(const std::vector<Eigen::Vector2d>& points, const Pose2& odom);
  const Pose2& map_odom() const { return map_odom_; }

 private:
  const ScanMatcher& m_;
  Pose2 map_odom_;
};

}  // namespace adfield
