#include "robots/diffdrive.hpp"

#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

void DiffDriveParams::validate(const char* where) const {
  require_finite_positive(where, "wheel_radius", wheel_radius);
  require_finite_positive(where, "wheel_base", wheel_base);
  require_finite_positive(where, "max-wheel-speed", max_wheel_speed);
  require_finite_positive(where, "max-wheel-accel", max_wheel_accel);
  require_finite_nonnegative(where, "radius", radius);
}

void GoToGoalParams::validate(const char* where) const {
  require_finite_positive(where, "goal-tolerance", position_tolerance);
  require_finite_positive(where, "turn-threshold", turn_threshold);
  require_finite_positive(where, "k_linear", k_linear);
  require_finite_positive(where, "k_angular", k_angular);
}

void OdometryParams::validate(const char* where) const {
  for (double a : {alpha1, alpha2, alpha3, alpha4}) require_finite_nonnegative(where, "odometry-alpha", a);
  require_finite_positive(where, "wheel-scale", left_scale);
  require_finite_positive(where, "wheel-scale", right_scale);
}

Pose2 arc_motion(double left, double right, double wheel_base) {
  const double ds = 0.5 * (left + right), dth = (right - left) / wheel_base;
  // Exact along the arc: the chord has length ds * sinc(dth / 2) at heading dth / 2.
  const double half = 0.5 * dth;
  const double chord = std::abs(half) < 1e-9 ? ds : ds * std::sin(half) / half;
  return {chord * std::cos(half), chord * std::sin(half), dth};
}

WheelTravel DiffDrive::step(double left_cmd, double right_cmd, double dt) {
  const double vmax = p_.max_wheel_speed, amax = p_.max_wheel_accel * dt;
  auto approach = [&](double w, double cmd) {
    cmd = std::clamp(cmd, -vmax, vmax);
    return w + std::clamp(cmd - w, -amax, amax);
  };
  const double wl1 = approach(wl_, left_cmd), wr1 = approach(wr_, right_cmd);
  // Each wheel ramps at the acceleration limit until it reaches its new speed, then holds it:
  // the travel is exact. The pose follows the arc of the two travels (exact when the speeds are
  // constant over the tick, second order in the ramp otherwise).
  auto travel = [&](double w0, double w1) {
    const double t_ramp = std::min(dt, std::abs(w1 - w0) / p_.max_wheel_accel);
    return (0.5 * (w0 + w1) * t_ramp + w1 * (dt - t_ramp)) * p_.wheel_radius;
  };
  WheelTravel w{travel(wl_, wl1), travel(wr_, wr1)};
  wl_ = wl1;
  wr_ = wr1;
  pose_ = pose_ * arc_motion(w.left, w.right, p_.wheel_base);
  return w;
}

WheelCommand go_to_goal(const Pose2& pose, const Eigen::Vector2d& goal, const GoToGoalParams& g,
                        const DiffDriveParams& d) {
  const Eigen::Vector2d e = goal - pose.position();
  const double dist = e.norm();
  WheelCommand c;
  if (dist <= g.position_tolerance) {
    c.at_goal = true;
    return c;
  }
  double err = wrap_angle(std::atan2(e.y(), e.x()) - pose.yaw);
  // Driving backwards is allowed when the goal is behind (the robots are symmetric).
  double dir = 1.0;
  if (std::abs(err) > M_PI / 2) {
    dir = -1.0;
    err = wrap_angle(err + M_PI);
  }
  const double vmax = d.max_speed(), wmax = 2.0 * vmax / d.wheel_base;
  const double omega = std::clamp(g.k_angular * err, -wmax, wmax);
  // Turn first; then drive with the heading corrected on the way, slowing as cos(err) and near the goal.
  const double v = std::abs(err) > g.turn_threshold ? 0.0 : dir * std::min(vmax, g.k_linear * dist) * std::cos(err);
  double left = (v - 0.5 * omega * d.wheel_base) / d.wheel_radius,
         right = (v + 0.5 * omega * d.wheel_base) / d.wheel_radius;
  const double over = std::max(std::abs(left), std::abs(right)) / d.max_wheel_speed;
  if (over > 1) left /= over, right /= over;
  c.left = left;
  c.right = right;
  return c;
}

const Pose2& Odometry::update(const WheelTravel& w, double wheel_base) {
  const Pose2 m = arc_motion(w.left * p_.left_scale, w.right * p_.right_scale, wheel_base);
  const double trans = std::hypot(m.x, m.y);
  // Decompose as rot1, trans, rot2 (rot1 = 0 for a motion in place).
  double rot1 = trans < 1e-12 ? 0.0 : std::atan2(m.y, m.x);
  // A backwards motion is a forward one of -trans (keeps rot1 small).
  double tr = trans;
  if (std::abs(rot1) > M_PI / 2) rot1 = wrap_angle(rot1 + M_PI), tr = -trans;
  double rot2 = wrap_angle(m.yaw - rot1);
  auto noisy = [&](double x, double var) { return var > 0 ? x + std::sqrt(var) * normal_(rng_) : x; };
  const double r1 = rot1, t2 = tr * tr, r2 = rot2;
  rot1 = noisy(r1, p_.alpha1 * r1 * r1 + p_.alpha2 * t2);
  tr = noisy(tr, p_.alpha3 * t2 + p_.alpha4 * (r1 * r1 + r2 * r2));
  rot2 = noisy(r2, p_.alpha1 * r2 * r2 + p_.alpha2 * t2);
  pose_ = pose_ * Pose2{0, 0, rot1} * Pose2{tr, 0, 0} * Pose2{0, 0, rot2};
  return pose_;
}

}  // namespace adfield
