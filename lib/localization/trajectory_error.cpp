#include "localization/trajectory_error.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "common/errors.hpp"

namespace adfield {

TrajectoryError trajectory_error(const std::vector<Pose2>& est, const std::vector<Pose2>& truth, int lag) {
  if (est.size() != truth.size() || est.empty())
    throw ParameterError("trajectory_error: the estimate and the truth need the same, non-zero length");
  if (lag < 1) throw ParameterError("trajectory_error: lag must be >= 1");
  TrajectoryError e;
  const size_t n = est.size();
  e.poses = static_cast<int>(n);
  double sp = 0, sh = 0;
  Eigen::Vector2d me = Eigen::Vector2d::Zero(), mt = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double dp = (est[i].position() - truth[i].position()).norm(),
                 dh = std::abs(wrap_angle(est[i].yaw - truth[i].yaw));
    sp += dp * dp;
    sh += dh * dh;
    e.position_max = std::max(e.position_max, dp);
    e.heading_max = std::max(e.heading_max, dh);
    me += est[i].position();
    mt += truth[i].position();
  }
  e.position_rmse = std::sqrt(sp / n);
  e.heading_rmse = std::sqrt(sh / n);
  // Horn's closed form in 2-D: the rotation that best maps the centred estimate onto the truth.
  me /= static_cast<double>(n);
  mt /= static_cast<double>(n);
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = est[i].position() - me, b = truth[i].position() - mt;
    sxx += a.dot(b);
    sxy += a.x() * b.y() - a.y() * b.x();
  }
  const double phi = std::atan2(sxy, sxx), c = std::cos(phi), s = std::sin(phi);
  double sa = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = est[i].position() - me;
    const Eigen::Vector2d aligned(c * a.x() - s * a.y(), s * a.x() + c * a.y());
    sa += (aligned + mt - truth[i].position()).squaredNorm();
  }
  e.ate = std::sqrt(sa / n);
  double st = 0, sr = 0;
  size_t m = 0;
  for (size_t i = 0; i + static_cast<size_t>(lag) < n; ++i) {
    const size_t j = i + static_cast<size_t>(lag);
    const Pose2 de = est[i].inverse() * est[j], dt = truth[i].inverse() * truth[j];
    const Pose2 err = dt.inverse() * de;
    st += err.x * err.x + err.y * err.y;
    sr += err.yaw * err.yaw;
    ++m;
  }
  if (m > 0) e.rpe_translation = std::sqrt(st / m), e.rpe_rotation = std::sqrt(sr / m);
  return e;
}

TrajectoryError pool_errors(const std::vector<TrajectoryError>& parts) {
  TrajectoryError t;
  double sp = 0, sh = 0, sa = 0, st = 0, sr = 0;
  for (const auto& p : parts) {
    const double n = p.poses;
    t.poses += p.poses;
    sp += n * p.position_rmse * p.position_rmse;
    sh += n * p.heading_rmse * p.heading_rmse;
    sa += n * p.ate * p.ate;
    st += n * p.rpe_translation * p.rpe_translation;
    sr += n * p.rpe_rotation * p.rpe_rotation;
    t.position_max = std::max(t.position_max, p.position_max);
    t.heading_max = std::max(t.heading_max, p.heading_max);
  }
  if (t.poses > 0) {
    const double n = t.poses;
    t.position_rmse = std::sqrt(sp / n);
    t.heading_rmse = std::sqrt(sh / n);
    t.ate = std::sqrt(sa / n);
    t.rpe_translation = std::sqrt(st / n);
    t.rpe_rotation = std::sqrt(sr / n);
  }
  return t;
}

}  // namespace adfield
