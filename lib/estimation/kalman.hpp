#pragma once
// Cooperative Kalman filter for the field value, gradient and Hessian at the formation centre
// (after Zhang & Leonard 2010; equations and covariances in docs/estimation.md).
#include <Eigen/Core>
#include <array>

#include "field/types.hpp"
#include "sensing/formation.hpp"

namespace adfield {

struct FilterParams {
  double sigma = 0.1;            ///< measurement noise std (the sensor's)
  double q_value = 1e-3;         ///< process noise of z_c per step
  double q_gradient = 1e-4;      ///< process noise of each gradient component per step
  double q_hessian = 1e-6;       ///< process noise of each Hessian component per step
  double q_hessian_move = 1e-4;  ///< extra Hessian variance per length^2 moved (third derivatives)
  double p0_value = 1.0;         ///< initial variances
  double p0_gradient = 1.0;
  double p0_hessian = 0.1;

  void validate(const char* where) const;
};

/// State s = [z_c, dz/dx, dz/dy, Hxx, Hxy, Hyy] at the centre: a local quadratic model. The
/// square formation alone sees Hxx + Hyy only together with z_c; the moves between steps (the
/// gradient changes by Hess * delta) separate them.
class CooperativeKF {
 public:
  static constexpr int N = 6;
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;

  CooperativeKF(const FilterParams& params, const FormationParams& formation, double dx);

  /// Initialises from the first four measurements: the corner-difference gradient and cross
  /// derivative, z_c from their mean with zero curvature, and the initial variances.
  void init(const std::array<double, 4>& p);
  /// Moves the estimate by delta (length units) and one step ts of the PDE with theta, v.
  void predict(const Vec2& delta, double ts, double theta, const Vec2& v);
  /// Measurement update with the four robots' values.
  void update(const std::array<double, 4>& p);

  double value() const { return s_(0); }
  Vec2 gradient() const { return Vec2(s_(1), s_(2)); }
  double laplacian() const { return s_(3) + s_(5); }
  /// [[Hxx, Hxy], [Hxy, Hyy]]
  Eigen::Matrix2d hessian() const;
  const Vec& state() const { return s_; }
  const Mat& covariance() const { return P_; }

 private:
  FilterParams params_;
  std::array<Vec2, 4> offsets_;
  Eigen::Matrix<double, 4, N> H_;  // measurement rows [1, a, b, a^2/2, a b, b^2/2]
  Eigen::Matrix4d R_;
  Vec s_ = Vec::Zero();
  Mat P_ = Mat::Identity();
};

/// The DESIGN's Laplacian from four robots: (sum p_i - 4 z_c) / dr^2, dr the robot-centre distance.
double laplacian_from_robots(const std::array<double, 4>& p, double z_c, double dr2);

}  // namespace adfield
