#pragma once
// Planar poses (x, y, yaw) in metres and radians, and their composition. The map frame has x along
// the field's rows and y along its columns (cell (r, c) is at (r, c) * cell size), so the field
// grid lies on the map frame with the identity transform (DESIGN, "High fidelity").
#include <cmath>

#include <Eigen/Core>

namespace adfield {

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

struct Pose2 {
  double x = 0, y = 0, yaw = 0;

  Eigen::Vector2d position() const { return {x, y}; }
  /// this * b: b expressed in this pose's frame, taken to this pose's parent frame.
  Pose2 operator*(const Pose2& b) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * b.x - s * b.y, y + s * b.x + c * b.y, wrap_angle(yaw + b.yaw)};
  }
  Pose2 inverse() const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {-c * x - s * y, s * x - c * y, wrap_angle(-yaw)};
  }
  /// A point in this pose's frame, in the parent frame.
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
};

}  // namespace adfield
