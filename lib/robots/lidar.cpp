#include "robots/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/errors.hpp"

namespace adfield {

void LidarParams::validate(const char* where) const {
  require_in(where, "lidar-beams", beams, 3, 100000);
  require_finite(where, "lidar angle_min", angle_min);
  require_finite_nonnegative(where, "lidar-range", range_min);
  require_finite_positive(where, "lidar-range", range_max);
  if (range_max <= range_min)
    throw ParameterError(where, "lidar-range",
                         "MAX must exceed MIN (got " + fmt_num(range_min) + "," + fmt_num(range_max) + ")");
  require_finite_positive(where, "lidar-rate", rate);
  require_finite_nonnegative(where, "lidar-range-sd", range_sd);
}

double ray_disc(const Eigen::Vector2d& origin, double angle, const Disc& d) {
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle)), w = origin - d.centre;
  const double b = u.dot(w), c = w.squaredNorm() - d.radius * d.radius;
  const double disc = b * b - c;
  if (c <= 0 || disc < 0) return std::numeric_limits<double>::infinity();
  const double t = -b - std::sqrt(disc);  // the nearer crossing
  return t >= 0 ? t : std::numeric_limits<double>::infinity();
}

std::vector<double> Lidar::scan(const Arena& arena, const Pose2& laser, const std::vector<Disc>& obstacles) {
  std::vector<double> r(static_cast<size_t>(p_.beams));
  const double inc = p_.increment();
  const Eigen::Vector2d o = laser.position();
  for (int i = 0; i < p_.beams; ++i) {
    // Cast a little past range_max so that noise can carry a hit on either side of it.
    const double ang = laser.yaw + p_.angle_min + i * inc;
    double d = arena.raycast(o, ang, p_.range_max + 5 * p_.range_sd);
    for (const Disc& disc : obstacles) d = std::min(d, ray_disc(o, ang, disc));
    if (d > p_.range_max + 5 * p_.range_sd) d = std::numeric_limits<double>::infinity();
    if (std::isfinite(d)) {
      d += p_.range_sd * normal_(rng_);
      if (d > p_.range_max)
        d = std::numeric_limits<double>::infinity();
      else if (d < p_.range_min)
        d = -std::numeric_limits<double>::infinity();
    }
    r[static_cast<size_t>(i)] = d;
  }
  return r;
}

std::vector<Eigen::Vector2d> scan_points(const std::vector<double>& ranges, double angle_min, double increment,
                                         double range_min, double range_max) {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(ranges.size());
  for (size_t i = 0; i < ranges.size(); ++i) {
    const double d = ranges[i];
    if (!std::isfinite(d) || d < range_min || d > range_max) continue;
    const double a = angle_min + static_cast<double>(i) * increment;
    pts.emplace_back(d * std::cos(a), d * std::sin(a));
  }
  return pts;
}

}  // namespace adfield
