#pragma once
// Scan-to-map ICP, point-to-line: each of a scan's points (laser frame) is matched to the nearest
// of the arena's walls as a segment (exact, from the arena's WallGrid), and the laser pose in the map minimises the sum
// of squared distances to the matched walls' lines by Gauss-Newton, from a guess (odometry). Pairs farther than a gate
// are outliers; the gate starts at max_correspondence and shrinks to trim_sigma times the residual RMSE (not below
// min_correspondence). docs/hifi.md has the equations.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "robots/arena.hpp"
#include "robots/pose.hpp"

namespace adfield {

struct IcpParams {
  int max_iterations = 30;
  double max_correspondence = 0.3;      ///< m: the first gate (and the largest)
  double min_correspondence = 0.03;     ///< m: the gate never shrinks below this
  double trim_sigma = 3.0;              ///< the gate: this times the residual RMSE of the last iteration
  int min_points = 30;                  ///< valid beams needed to try
  int min_inliers = 30;                 ///< matched points needed to trust the result
  double converged_translation = 1e-4;  ///< m: converged when a step is below this ...
  double converged_rotation = 1e-4;     ///< rad: ... and below this
  double max_jump = 0.5;                ///< m: further from the guess is "diverged"
  double min_constraint = 0.02;         ///< below this smallest eigenvalue of mean(n n^T): "degenerate"
  double fit_distance = 0.05;           ///< m: a point this close to a wall at the result fits the map
  double min_fit_share = 0.5;           ///< a converged match with fewer fitting points than this share: "poor_fit"

  void validate(const char* where) const;
};

enum class IcpStatus : int {
  converged = 0,
  too_few_points = 1,   ///< fewer valid beams than min_points
  too_few_inliers = 2,  ///< fewer matched points than min_inliers
  max_iterations = 3,   ///< the iteration cap was hit before the step became small (never "converged")
  diverged = 4,         ///< the pose went further than max_jump from the guess
  degenerate = 5,       ///< the walls seen do not fix the position in some direction (a corridor), or no
                        ///< finite Gauss-Newton step exists
  poor_fit = 6,         ///< converged, but fewer than min_fit_share of the beams lie within fit_distance
                        ///< of a wall: the map is not the one the scan saw (or the scan mostly sees
                        ///< things that are not on it)
};
inline constexpr const char* kIcpStatusNames =
    "0 converged, 1 too_few_points, 2 too_few_inliers, 3 max_iterations, 4 diverged, 5 degenerate, 6 poor_fit";
const char* icp_status_name(IcpStatus s);
/// The status of a match that kept enough inliers and stayed within max_jump: degenerate when a
/// Gauss-Newton step was not finite (the walls seen fix no pose) or when it converged with the
/// smallest eigenvalue of mean(n n^T) below min_constraint (a corridor); else converged, or
/// max_iterations when the cap came first.
IcpStatus final_icp_status(bool converged, bool singular_step, double constraint, double min_constraint);

struct IcpResult {
  Pose2 pose;  ///< map -> laser (the guess when the match failed)
  IcpStatus status = IcpStatus::too_few_points;
  int iterations = 0;
  int points = 0;                                               ///< valid beams
  int inliers = 0;                                              ///< matched at the last iteration
  double rmse = 0;                                              ///< m, point-to-line residual over the inliers
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Constant(NAN);  ///< of (x, y, yaw): s^2 (J^T J)^-1
  /// Smallest eigenvalue of the mean of n n^T over the inliers' wall normals: 0 when every wall
  /// seen is parallel (position along them undetermined), 0.5 at most (walls in every direction).
  double constraint = 0;
  /// Share of the valid beams within fit_distance of a wall at the result (of the last pose
  /// evaluated when the match failed): the match quality that needs no truth. A wrong map
  /// lowers it; so do returns from things off the map (the other robots: about 18 %).
  double fit_share = 0;
  /// The pose is worth using: converged, or the best iterate at the iteration cap when it fits
  /// the map (fit_share) and fixes the pose (constraint). Localizer falls back to odometry otherwise.
  bool usable = false;
  bool ok() const { return status == IcpStatus::converged; }
};

class ScanMatcher {
 public:
  ScanMatcher(const Arena& arena, const IcpParams& p);
  ~ScanMatcher();
  ScanMatcher(const ScanMatcher&) = delete;
  ScanMatcher& operator=(const ScanMatcher&) = delete;
  /// Matches points (laser frame) from guess (map -> laser).
  IcpResult match(const std::vector<Eigen::Vector2d>& points, const Pose2& guess) const;
  const IcpParams& params() const { return p_; }

 private:
  struct Index;
  struct Pass;
  Pass evaluate(const std::vector<Eigen::Vector2d>& points, const Pose2& at, double gate) const;
  IcpParams p_;
  std::unique_ptr<Index> index_;
};

}  // namespace adfield
