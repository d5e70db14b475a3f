#pragma once
// Errors of an estimated trajectory against the true one (both map -> laser, same timestamps):
//  * position and heading RMSE and maximum, as they are;
//  * ATE: the position RMSE after the rigid 2-D motion that best aligns the estimate to the truth
//    (Horn / Umeyama, without scale), so that a constant offset of the frame is not counted;
//  * RPE over a lag of `lag` poses: the RMSE of the relative motion's error, translation and rotation
//    (Sturm et al., the TUM RGB-D benchmark's definitions, in 2-D).
#include <vector>

#include "robots/pose.hpp"

namespace adfield {

struct TrajectoryError {
  int poses = 0;
  double position_rmse = 0, position_max = 0;    ///< m
  double heading_rmse = 0, heading_max = 0;      ///< rad
  double ate = 0;                                ///< m, after alignment
  double rpe_translation = 0, rpe_rotation = 0;  ///< m and rad over the lag
};

/// Errors of estimate against truth (equal lengths, >= 1). lag: poses between RPE pairs (>= 1).
TrajectoryError trajectory_error(const std::vector<Pose2>& estimate, const std::vector<Pose2>& truth, int lag);

/// Pools several robots' errors (RMSEs combined by their number of poses, maxima by max).
TrajectoryError pool_errors(const std::vector<TrajectoryError>& parts);

}  // namespace adfield
