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

/// One pass at a pose: the correspondences within the gate and their normal equations.
struct ScanMatcher::Pass {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();  ///< sum of n n^T
  double sse = 0;
  int n = 0;    ///< inliers: points within the gate of their nearest wall
  int fit = 0;  ///< points within fit_distance of a wall
  double rmse() const { return std::sqrt(sse / n); }
};

ScanMatcher::Pass ScanMatcher::evaluate(const std::vector<Eigen::Vector2d>& points, const Pose2& at,
                                        double gate) const {
  const Index& ix = *index_;
  const double c = std::cos(at.yaw), s = std::sin(at.yaw);
  Pass ps;
  // The nearest wall within the gate is the nearest within the larger of gate and fit distance
  // when it is within the gate: one search serves both.
  const double reach = std::max(gate, p_.fit_distance);
  for (const Eigen::Vector2d& pl : points) {
    const Eigen::Vector2d rel(c * pl.x() - s * pl.y(), s * pl.x() + c * pl.y());  // R p
    const V q(at.x + rel.x(), at.y + rel.y());
    // The nearest wall as a segment: points far from every wall, such as returns from the other
    // robots, find none.
    const auto [w, dist] = ix.grid.nearest(q, reach);
    ps.fit += dist <= p_.fit_distance;
    if (w < 0 || dist > gate) continue;
    const Segment& wall = ix.grid.walls()[static_cast<size_t>(w)];
    const Eigen::Vector2d& nrm = ix.normals[static_cast<size_t>(w)];
    const double res = nrm.dot(q - wall.a);
    // d res / d (x, y, yaw), the rotation about the laser's position.
    const Eigen::Vector3d J(nrm.x(), nrm.y(), nrm.x() * -rel.y() + nrm.y() * rel.x());
    ps.H += J * J.transpose();
    ps.g += J * res;
    ps.scatter += nrm * nrm.transpose();
    ps.sse += res * res;
    ++ps.n;
  }
  return ps;
}

IcpResult ScanMatcher::match(const std::vector<Eigen::Vector2d>& points, const Pose2& guess) const {
  IcpResult r;
  r.pose = guess;
  r.points = static_cast<int>(points.size());
  if (r.points < p_.min_points) return r;
  Pose2 pose = guess, best = guess, before = guess;
  int best_it = -1;
  double gate = p_.max_correspondence, best_rmse = INFINITY, before_rmse = INFINITY;
  Eigen::Vector3d last_step = Eigen::Vector3d::Zero();
  auto small = [&](const Eigen::Vector3d& d) {
    return std::hypot(d(0), d(1)) < p_.converged_translation && std::abs(d(2)) < p_.converged_rotation;
  };
  Pass ps;
  bool converged = false, singular = false, final_pass = false;
  // Each pass: correspondences at the current pose, then one Gauss-Newton step. Once the result
  // is settled (a small step, a cycle, the cap) one more pass evaluates the residuals and the
  // covariance at it.
  for (int it = 0;; ++it) {
    ps = evaluate(points, pose, gate);
    r.iterations = it;
    r.fit_share = static_cast<double>(ps.fit) / r.points;
    if (ps.n < p_.min_inliers) {
      r.inliers = ps.n;
      r.status = IcpStatus::too_few_inliers;
      return r;
    }
    if (final_pass) break;
    if (ps.rmse() < best_rmse) best = pose, best_rmse = ps.rmse(), best_it = it;
    if (it >= p_.max_iterations) {  // the cap: the best iterate, evaluated again unless it is this one
      if (best_it == it) break;
      pose = best;
      final_pass = true;
      continue;
    }
    const Eigen::Vector3d step = ps.H.ldlt().solve(-ps.g);
    if (!step.allFinite()) {  // no finite Gauss-Newton step: the walls seen fix no pose
      singular = true;
      break;
    }
    // A step that undoes the last one: near a corner a point's nearest wall flips between two
    // walls from one pose to the other, and Gauss-Newton swings between them forever. The two
    // poses are within the convergence thresholds: the one with the lower residual is the result.
    if (it > 0 && small(step + last_step) && !small(step)) {
      converged = final_pass = true;
      pose = before_rmse < ps.rmse() ? before : pose;
      continue;
    }
    before = pose, before_rmse = ps.rmse(), last_step = step;
    pose = Pose2{pose.x + step(0), pose.y + step(1), wrap_angle(pose.yaw + step(2))};
    if (std::hypot(pose.x - guess.x, pose.y - guess.y) > p_.max_jump) {
      r.inliers = ps.n;
      r.status = IcpStatus::diverged;
      return r;
    }
    gate = std::clamp(p_.trim_sigma * ps.rmse(), p_.min_correspondence, p_.max_correspondence);
    converged = final_pass = small(step);
  }
  r.inliers = ps.n;
  r.rmse = ps.rmse();
  r.pose = pose;
  const double s2 = ps.n > 3 ? ps.sse / (ps.n - 3) : ps.sse;
  // (J^T J)^-1 through its eigenvalues, floored, so that a degenerate direction gets a huge but
  // finite variance.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eh(ps.H);
  const Eigen::Vector3d lam = eh.eigenvalues().cwiseMax(1e-12 * std::max(eh.eigenvalues()(2), 1e-300));
  r.covariance = s2 * eh.eigenvectors() * lam.cwiseInverse().asDiagonal() * eh.eigenvectors().transpose();
  r.constraint = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(ps.scatter / ps.n).eigenvalues()(0);
  r.status = final_icp_status(converged, singular, r.constraint, p_.min_constraint);
  if (r.status == IcpStatus::converged && !(r.fit_share >= p_.min_fit_share)) r.status = IcpStatus::poor_fit;
  // At the cap the best iterate is kept when it fits the map and fixes the pose: usable, though
  // not converged.
  r.usable = r.status == IcpStatus::converged || (r.status == IcpStatus::max_iterations &&
                                                  r.fit_share >= p_.min_fit_share && r.constraint >= p_.min_constraint);
  return r;
}

}  // namespace adfield
