#include "localization/icp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "common/errors.hpp"

namespace adfield {

namespace {
using V = Eigen::Vector2d;
}  // namespace

void IcpParams::validate(const char* where) const {
  require_at_least(where, "icp-max-iterations", max_iterations, 1);
  require_finite_positive(where, "icp-max-correspondence", max_correspondence);
  require_finite_positive(where, "icp-min-correspondence", min_correspondence);
  if (min_correspondence > max_correspondence)
    throw ParameterError(
        where, "icp-min-correspondence",
        "exceeds --icp-max-correspondence (" + fmt_num(min_correspondence) + " > " + fmt_num(max_correspondence) + ")");
  require_finite_positive(where, "icp trim_sigma", trim_sigma);
  require_at_least(where, "icp-min-points", min_points, 3);
  require_at_least(where, "icp min_inliers", min_inliers, 3);
  require_finite_positive(where, "icp converged_translation", converged_translation);
  require_finite_positive(where, "icp converged_rotation", converged_rotation);
  require_finite_positive(where, "icp-max-jump", max_jump);
  require_finite_positive(where, "icp-fit-distance", fit_distance);
  if (!(min_fit_share >= 0 && min_fit_share <= 1))
    throw ParameterError(where, "icp-min-fit-share", "must be in [0, 1] (got " + fmt_num(min_fit_share) + ")");
  require_finite_nonnegative(where, "icp min_constraint", min_constraint);
}

IcpStatus final_icp_status(bool converged, bool singular_step, double constraint, double min_constraint) {
  if (singular_step || (converged && !(constraint >= min_constraint))) return IcpStatus::degenerate;
  return converged ? IcpStatus::converged : IcpStatus::max_iterations;
}

const char* icp_status_name(IcpStatus s) {
  switch (s) {
    case IcpStatus::converged:
      return "converged";
    case IcpStatus::too_few_points:
      return "too_few_points";
    case IcpStatus::too_few_inliers:
      return "too_few_inliers";
    case IcpStatus::max_iterations:
      return "max_iterations";
    case IcpStatus::diverged:
      return "diverged";
    case IcpStatus::degenerate:
      return "degenerate";
    case IcpStatus::poor_fit:
      return "poor_fit";
  }
  return "unknown";
}

/// The walls in their grid (a copy: the matcher does not hold on to the arena) and their unit normals.
struct ScanMatcher::Index {
  WallGrid grid;
  std::vector<Eigen::Vector2d> normals;
};

ScanMatcher::ScanMatcher(const Arena& arena, const IcpParams& p) : p_(p), index_(std::make_unique<Index>()) {
  p_.validate("icp");
  index_->grid = arena.grid();
  for (const Segment& s : index_->grid.walls()) {
    const Eigen::Vector2d d = s.b - s.a;
    index_->normals.emplace_back(-d.y() / d.norm(), d.x() / d.norm());
  }
}

ScanMatcher::~ScanMatcher() = default;

IcpResult ScanMatcher::match(const std::vector<Eigen::Vector2d>& points, const Pose2& guess) const {
  IcpResult r;
  r.pose = guess;
  r.points = static_cast<int>(points.size());
  if (r.points < p_.min_points) return r;
  const Index& ix = *index_;
  double x = guess.x, y = guess.y, th = guess.yaw;
  double gate = p_.max_correspondence;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double sse = 0;
  int n = 0, fit = 0;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  bool converged = false, singular = false;
  // Each pass: correspondences at the current pose, then one Gauss-Newton step. After a step
  // below the thresholds one more pass evaluates the residuals and the covariance at the result.
  for (int it = 0; it <= p_.max_iterations; ++it) {
    const double c = std::cos(th), s = std::sin(th);
    H.setZero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    scatter.setZero();
    sse = 0;
    n = 0;
    fit = 0;
    // The nearest wall within the gate is the nearest within the larger of gate and fit distance
    // when it is within the gate: one search serves both.
    const double reach = std::max(gate, p_.fit_distance);
    for (const Eigen::Vector2d& pl : points) {
      const Eigen::Vector2d rel(c * pl.x() - s * pl.y(), s * pl.x() + c * pl.y());  // R p
      const double q[2] = {x + rel.x(), y + rel.y()};
      // The nearest wall within the gate, as a segment: points far from every wall, such as
      // returns from the other robots, find none.
      const auto [w, dist] = ix.grid.nearest(V(q[0], q[1]), reach);
      fit += dist <= p_.fit_distance;
      if (w < 0 || dist > gate) continue;
      const Segment& wall = ix.grid.walls()[static_cast<size_t>(w)];
      const Eigen::Vector2d& nrm = ix.normals[static_cast<size_t>(w)];
      const double res = nrm.x() * (q[0] - wall.a.x()) + nrm.y() * (q[1] - wall.a.y());
      // d res / d (x, y, yaw), the rotation about the laser's position.
      const Eigen::Vector3d J(nrm.x(), nrm.y(), nrm.x() * -rel.y() + nrm.y() * rel.x());
      H += J * J.transpose();
      g += J * res;
      scatter += nrm * nrm.transpose();
      sse += res * res;
      ++n;
    }
    r.iterations = it;
    r.fit_share = static_cast<double>(fit) / r.points;
    if (n < p_.min_inliers) {
      r.inliers = n;
      r.status = IcpStatus::too_few_inliers;
      return r;
    }
    if (converged) break;
    if (it == p_.max_iterations) break;
    const Eigen::Vector3d step = H.ldlt().solve(-g);
    if (!step.allFinite()) {  // no finite Gauss-Newton step: the walls seen fix no pose
      singular = true;
      break;
    }
    x += step(0);
    y += step(1);
    th = wrap_angle(th + step(2));
    if (std::hypot(x - guess.x, y - guess.y) > p_.max_jump) {
      r.inliers = n;
      r.status = IcpStatus::diverged;
      return r;
    }
    gate = std::clamp(p_.trim_sigma * std::sqrt(sse / n), p_.min_correspondence, p_.max_correspondence);
    converged = std::hypot(step(0), step(1)) < p_.converged_translation && std::abs(step(2)) < p_.converged_rotation;
  }
  r.inliers = n;
  r.rmse = std::sqrt(sse / n);
  r.pose = Pose2{x, y, th};
  const double s2 = n > 3 ? sse / (n - 3) : sse;
  // (J^T J)^-1 through its eigenvalues, floored, so that a degenerate direction gets a huge but
  // finite variance.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eh(H);
  const Eigen::Vector3d lam = eh.eigenvalues().cwiseMax(1e-12 * std::max(eh.eigenvalues()(2), 1e-300));
  r.covariance = s2 * eh.eigenvectors() * lam.cwiseInverse().asDiagonal() * eh.eigenvectors().transpose();
  r.constraint = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter / n).eigenvalues()(0);
  r.status = final_icp_status(converged, singular, r.constraint, p_.min_constraint);
  if (r.status == IcpStatus::converged && !(r.fit_share >= p_.min_fit_share)) r.status = IcpStatus::poor_fit;
  return r;
}

}  // namespace adfield
