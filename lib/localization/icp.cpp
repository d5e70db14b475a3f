#include "localization/icp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

#include <Eigen/Dense>

#include "common/errors.hpp"

namespace adfield {

namespace {
using V = Eigen::Vector2d;
constexpr size_t kNeighbours = 4;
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
  require_finite_nonnegative(where, "icp min_constraint", min_constraint);
  require_finite_positive(where, "icp map_resolution", map_resolution);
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
  }
  return "unknown";
}

/// The walls sampled as points, each knowing its wall: nanoflann's dataset adaptor.
struct ScanMatcher::Index {
  std::vector<Eigen::Vector2d> pts;
  std::vector<int> wall;
  std::vector<Segment> walls;
  std::vector<Eigen::Vector2d> normals;

  size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return pts[i][static_cast<Eigen::Index>(d)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }

  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Index>, Index, 2>;
  std::unique_ptr<Tree> tree;
};

ScanMatcher::ScanMatcher(const Arena& arena, const IcpParams& p) : p_(p), index_(std::make_unique<Index>()) {
  p_.validate("icp");
  Index& ix = *index_;
  ix.walls = arena.walls();
  for (size_t w = 0; w < ix.walls.size(); ++w) {
    const Segment& s = ix.walls[w];
    const Eigen::Vector2d d = s.b - s.a;
    const double len = d.norm();
    ix.normals.emplace_back(-d.y() / len, d.x() / len);
    const int n = std::max(1, static_cast<int>(std::ceil(len / p_.map_resolution)));
    for (int i = 0; i <= n; ++i) {
      ix.pts.push_back(s.a + d * (static_cast<double>(i) / n));
      ix.wall.push_back(static_cast<int>(w));
    }
  }
  ix.tree = std::make_unique<Index::Tree>(2, ix, nanoflann::KDTreeSingleIndexAdaptorParams(10));
}

ScanMatcher::~ScanMatcher() = default;

size_t ScanMatcher::map_points() const { return index_->pts.size(); }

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
  int n = 0;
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
    // The search is bounded by the gate (plus the sampling step, since a wall within the gate has
    // a sample within gate + resolution / 2): points far from every wall, such as returns from
    // the other robots, end early.
    const double bound = gate + p_.map_resolution;
    for (const Eigen::Vector2d& pl : points) {
      const Eigen::Vector2d rel(c * pl.x() - s * pl.y(), s * pl.x() + c * pl.y());  // R p
      const double q[2] = {x + rel.x(), y + rel.y()};
      // The nearest wall samples; of their walls, the one nearest as a segment (near a corner the
      // nearest sample may lie on the other wall).
      uint32_t idx[kNeighbours];
      double d2[kNeighbours];
      nanoflann::KNNResultSet<double, uint32_t> found(kNeighbours);
      found.init(idx, d2);
      d2[kNeighbours - 1] = bound * bound;
      ix.tree->findNeighbors(found, q, nanoflann::SearchParams());
      if (found.size() == 0) continue;
      int w = ix.wall[idx[0]];
      double best = std::numeric_limits<double>::infinity();
      for (size_t j = 0; j < found.size(); ++j) {
        const int wj = ix.wall[idx[j]];
        const double dj = segment_distance(V(q[0], q[1]), ix.walls[static_cast<size_t>(wj)]);
        if (dj < best) best = dj, w = wj;
      }
      if (best > gate) continue;
      const Eigen::Vector2d& nrm = ix.normals[static_cast<size_t>(w)];
      const double res = nrm.x() * (q[0] - ix.walls[static_cast<size_t>(w)].a.x()) +
                         nrm.y() * (q[1] - ix.walls[static_cast<size_t>(w)].a.y());
      // d res / d (x, y, yaw), the rotation about the laser's position.
      const Eigen::Vector3d J(nrm.x(), nrm.y(), nrm.x() * -rel.y() + nrm.y() * rel.x());
      H += J * J.transpose();
      g += J * res;
      scatter += nrm * nrm.transpose();
      sse += res * res;
      ++n;
    }
    r.iterations = it;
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
  return r;
}

}  // namespace adfield
