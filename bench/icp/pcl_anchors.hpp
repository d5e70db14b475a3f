#pragma once
// The PCL anchors of bench-icp: what a PCL user localising a planar LiDAR against known walls
// would pick, each run on the same scans and guesses as ours.
//   point-to-point:  IterativeClosestPoint with TransformationEstimation2D against 1 cm wall samples;
//   point-to-plane:  IterativeClosestPointWithNormals, TransformationEstimationPointToPlane (LM) with
//                    the planar 3-DOF warp (WarpPointRigid3D), samples carrying their wall's normal;
//   point-to-line:   PCL's ICP loop with a 3-DOF Gauss-Newton point-to-line step (below), the
//                    same step ours takes, so that the difference is the loop and the search.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <pcl/registration/transformation_estimation_point_to_plane.h>
#include <pcl/registration/warp_point_rigid_3d.h>

#include <Eigen/Dense>

namespace bench {

using PN = pcl::PointNormal;

/// One Gauss-Newton step of point-to-line in (x, y, yaw) on PCL's correspondences: the source
/// already moved by the current estimate, the target's normals the walls'.
class PointToLine2D : public pcl::registration::TransformationEstimation<PN, PN, float> {
 public:
  using Matrix4 = pcl::registration::TransformationEstimation<PN, PN, float>::Matrix4;
  void estimateRigidTransformation(const pcl::PointCloud<PN>& src, const pcl::PointCloud<PN>& tgt,
                                   Matrix4& T) const override {
    pcl::Correspondences c;
    for (std::size_t i = 0; i < src.size(); ++i) c.emplace_back(static_cast<int>(i), static_cast<int>(i), 0.f);
    estimateRigidTransformation(src, tgt, c, T);
  }
  void estimateRigidTransformation(const pcl::PointCloud<PN>& src, const pcl::Indices& is,
                                   const pcl::PointCloud<PN>& tgt, Matrix4& T) const override {
    pcl::Correspondences c;
    for (std::size_t i = 0; i < is.size(); ++i) c.emplace_back(is[i], static_cast<int>(i), 0.f);
    estimateRigidTransformation(src, tgt, c, T);
  }
  void estimateRigidTransformation(const pcl::PointCloud<PN>& src, const pcl::Indices& is,
                                   const pcl::PointCloud<PN>& tgt, const pcl::Indices& it, Matrix4& T) const override {
    pcl::Correspondences c;
    for (std::size_t i = 0; i < is.size(); ++i) c.emplace_back(is[i], it[i], 0.f);
    estimateRigidTransformation(src, tgt, c, T);
  }
  void estimateRigidTransformation(const pcl::PointCloud<PN>& src, const pcl::PointCloud<PN>& tgt,
                                   const pcl::Correspondences& corr, Matrix4& T) const override {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const pcl::Correspondence& k : corr) {
      const PN& p = src[static_cast<std::size_t>(k.index_query)];
      const PN& q = tgt[static_cast<std::size_t>(k.index_match)];
      const double nx = q.normal_x, ny = q.normal_y;
      const double r = nx * (p.x - q.x) + ny * (p.y - q.y);
      const Eigen::Vector3d J(nx, ny, -nx * p.y + ny * p.x);
      H += J * J.transpose();
      g += J * r;
    }
    const Eigen::Vector3d d = H.ldlt().solve(-g);
    T.setIdentity();
    if (!d.allFinite()) return;
    const float c = static_cast<float>(std::cos(d(2))), s = static_cast<float>(std::sin(d(2)));
    T(0, 0) = c, T(0, 1) = -s, T(1, 0) = s, T(1, 1) = c;
    T(0, 3) = static_cast<float>(d(0)), T(1, 3) = static_cast<float>(d(1));
  }
};

enum class Anchor { point_to_point, point_to_plane, point_to_line };

inline const char* anchor_name(Anchor a) {
  switch (a) {
    case Anchor::point_to_point:
      return "PCL point-to-point 2D";
    case Anchor::point_to_plane:
      return "PCL point-to-plane 3-DOF";
    case Anchor::point_to_line:
      return "PCL loop + point-to-line";
  }
  return "?";
}

/// A configured ICP of the anchor's kind against the target (samples with their walls' normals).
inline pcl::shared_ptr<pcl::IterativeClosestPoint<PN, PN>> make_anchor(Anchor a, const pcl::PointCloud<PN>::Ptr& target,
                                                                       double max_correspondence, int max_iterations) {
  pcl::shared_ptr<pcl::IterativeClosestPoint<PN, PN>> icp;
  switch (a) {
    case Anchor::point_to_point:
      icp = pcl::make_shared<pcl::IterativeClosestPoint<PN, PN>>();
      icp->setTransformationEstimation(pcl::make_shared<pcl::registration::TransformationEstimation2D<PN, PN>>());
      break;
    case Anchor::point_to_plane: {
      icp = pcl::make_shared<pcl::IterativeClosestPointWithNormals<PN, PN>>();
      auto te = pcl::make_shared<pcl::registration::TransformationEstimationPointToPlane<PN, PN>>();
      te->setWarpFunction(pcl::make_shared<pcl::registration::WarpPointRigid3D<PN, PN>>());
      icp->setTransformationEstimation(te);
      break;
    }
    case Anchor::point_to_line:
      icp = pcl::make_shared<pcl::IterativeClosestPoint<PN, PN>>();
      icp->setTransformationEstimation(pcl::make_shared<PointToLine2D>());
      break;
  }
  icp->setInputTarget(target);
  icp->setMaxCorrespondenceDistance(max_correspondence);
  icp->setMaximumIterations(max_iterations);
  // PCL stops when the squared change of the transform falls below this: 1e-8 is about our
  // convergence step (1e-4 m).
  icp->setTransformationEpsilon(1e-8);
  icp->setEuclideanFitnessEpsilon(1e-10);
  return icp;
}

}  // namespace bench
