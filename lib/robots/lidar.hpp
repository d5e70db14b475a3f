#pragma once
// A 2-D LiDAR ray-cast against the arena: beams at angle_min + i * increment in the laser frame
// (the laser sits at the robot's base frame), the true range plus Gaussian noise, reported as
// +inf when nothing is hit within range_max (REP 117) and -inf when the hit is nearer than
// range_min. Scans are instantaneous (no motion during a sweep).
#include <cstdint>
#include <random>
#include <vector>

#include "robots/arena.hpp"
#include "robots/pose.hpp"

namespace adfield {

/// A disc in the map (a robot's footprint as the other robots' LiDARs see it).
struct Disc {
  Eigen::Vector2d centre;
  double radius;
};

/// Distance along the ray from origin in direction angle to the disc, or +inf when it misses (or
/// the origin is inside it).
double ray_disc(const Eigen::Vector2d& origin, double angle, const Disc& d);

struct LidarParams {
  int beams = 720;
  double angle_min = -M_PI;                 ///< rad, first beam
  double range_min = 0.1, range_max = 6.0;  ///< m
  double rate = 10.0;                       ///< Hz
  double range_sd = 0.01;                   ///< m, Gaussian range noise

  void validate(const char* where) const;
  double increment() const { return 2.0 * M_PI / beams; }
};

class Lidar {
 public:
  Lidar(const LidarParams& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  /// One scan from the laser pose in the map: ranges in metres. obstacles: discs that also stop
  /// the beams (the other robots), as (centre, radius).
  std::vector<double> scan(const Arena& arena, const Pose2& laser, const std::vector<Disc>& obstacles = {});
  const LidarParams& params() const { return p_; }

 private:
  LidarParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

/// The end points of a scan's valid beams (finite, within [range_min, range_max]) in the laser frame.
std::vector<Eigen::Vector2d> scan_points(const std::vector<double>& ranges, double angle_min, double increment,
                                         double range_min, double range_max);

}  // namespace adfield
