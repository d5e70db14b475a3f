#pragma once
// A map's scores against the true field at one step (episode_loop.cpp's record stage).
#include <array>

#include <Eigen/Core>

#include "field/types.hpp"

namespace adfield {

/// The root mean square of z - zh over every cell.
double map_rmse(const Eigen::Ref<const Frame>& z, const Frame& zh);

/// Calibration of the uncertainty over the interior cells (the ring is known to be 0): the shares
/// within +-1, 2 and 3 sd (cover), and the mean negative log predictive density of the true value
/// under N(mu, sd^2) (nlpd), sd floored at 1e-6. NaN for a frame without interior cells.
void map_calibration(const Eigen::Ref<const Frame>& z, const Frame& mu, const Frame& sd, std::array<double, 3>& cover,
                     double& nlpd);

}  // namespace adfield
