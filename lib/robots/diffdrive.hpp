#pragma once
// A differential-drive robot (unicycle kinematics with wheel speed and acceleration limits), a
// go-to-goal controller (turn in place, then drive, slowing near the goal) and wheel odometry
// with the alpha1..alpha4 noise model, so that it drifts. Defaults are a TurtleBot3 Burger's.
#include <cstdint>
#include <random>

#include "robots/pose.hpp"

namespace adfield {

struct DiffDriveParams {
  double wheel_radius = 0.033;    ///< m
  double wheel_base = 0.160;      ///< distance between the wheels, m
  double max_wheel_speed = 6.67;  ///< rad/s (0.22 m/s at the rim)
  double max_wheel_accel = 20.0;  ///< rad/s^2
  double radius = 0.105;          ///< footprint radius, m: the clearance kept from walls

  void validate(const char* where) const;
  double max_speed() const { return max_wheel_speed * wheel_radius; }
};

/// Wheel travel over one tick (m, rim distance): what the encoders measure.
struct WheelTravel {
  double left = 0, right = 0;
};

class DiffDrive {
 public:
  DiffDrive(const DiffDriveParams& p, const Pose2& start) : p_(p), pose_(start) {}
  /// Commands wheel speeds (rad/s) for dt: clamped to the speed limit, reached within the
  /// acceleration limit; the pose is integrated exactly along the arc. Returns the wheel travel.
  WheelTravel step(double left_cmd, double right_cmd, double dt);
  const Pose2& pose() const { return pose_; }
  double left_speed() const { return wl_; }
  double right_speed() const { return wr_; }
  const DiffDriveParams& params() const { return p_; }

 private:
  DiffDriveParams p_;
  Pose2 pose_;
  double wl_ = 0, wr_ = 0;
};

/// Pose change from wheel travel along the arc (exact for constant wheel speeds over the tick).
Pose2 arc_motion(double left, double right, double wheel_base);

struct GoToGoalParams {
  double position_tolerance = 0.005;  ///< m: at the goal within this
  double turn_threshold =
      1.2;                 ///< rad: turn in place while the heading error exceeds this (else drive, slowed by cos e)
  double k_linear = 2.0;   ///< 1/s: forward speed = k * distance (slowing near the goal), capped
  double k_angular = 4.0;  ///< 1/s: turn rate = k * heading error, capped

  void validate(const char* where) const;
};

/// Wheel speed commands (rad/s) taking a robot at pose towards goal; zero at the goal. The
/// (v, omega) pair is scaled down together when a wheel would exceed its limit.
struct WheelCommand {
  double left = 0, right = 0;
  bool at_goal = false;
};
WheelCommand go_to_goal(const Pose2& pose, const Eigen::Vector2d& goal, const GoToGoalParams& g,
                        const DiffDriveParams& d);

/// The odometry motion model of Thrun, Burgard and Fox (Probabilistic Robotics, table 5.6, and ROS
/// amcl's "diff"): a motion is rot1, trans, rot2, and each is disturbed by zero-mean Gaussian
/// noise whose STANDARD DEVIATION is sqrt of a variance quadratic in the motion:
///   sd(rot1)  = sqrt(alpha1 rot1^2 + alpha2 trans^2)
///   sd(trans) = sqrt(alpha3 trans^2 + alpha4 (rot1^2 + rot2^2))
///   sd(rot2)  = sqrt(alpha1 rot2^2 + alpha2 trans^2)
/// (standard deviations linear in the motion). The encoders also see a systematic wheel-radius
/// error (left/right scale), the main cause of real odometry drift.
struct OdometryParams {
  double alpha1 = 0.002, alpha2 = 0.002, alpha3 = 0.002, alpha4 = 0.002;
  double left_scale = 1.004, right_scale = 0.996;  ///< assumed / true wheel radius

  void validate(const char* where) const;
};

class Odometry {
 public:
  Odometry(const OdometryParams& p, std::uint64_t seed) : p_(p), rng_(seed) {}
  /// Integrates one tick of wheel travel (the true travel; the scale error and the noise are
  /// applied here). Returns the odometry pose (odom -> base).
  const Pose2& update(const WheelTravel& w, double wheel_base);
  const Pose2& pose() const { return pose_; }

 private:
  OdometryParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  Pose2 pose_;
};

}  // namespace adfield
