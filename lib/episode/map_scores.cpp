#include "episode/map_scores.hpp"

#include <algorithm>
#include <cmath>

namespace adfield {

double map_rmse(const Eigen::Ref<const Frame>& z, const Frame& zh) {
  return std::sqrt((z - zh).square().sum() / static_cast<double>(z.size()));
}

void map_calibration(const Eigen::Ref<const Frame>& z, const Frame& mu, const Frame& sd, std::array<double, 3>& cover,
                     double& nlpd) {
  constexpr double kHalfLog2Pi = 0.91893853320467274;
  double inside[3] = {0, 0, 0}, nl = 0, n = 0;
  for (Eigen::Index r = 1; r + 1 < z.rows(); ++r)
    for (Eigen::Index c = 1; c + 1 < z.cols(); ++c) {
      const double e = z(r, c) - mu(r, c), s = std::max(sd(r, c), 1e-6);
      for (int j = 0; j < 3; ++j)
        if (std::abs(e) <= (j + 1.0) * s) inside[j] += 1;
      nl += kHalfLog2Pi + std::log(s) + 0.5 * (e / s) * (e / s);
      n += 1;
    }
  for (int j = 0; j < 3; ++j) cover[static_cast<size_t>(j)] = n > 0 ? inside[j] / n : NAN;
  nlpd = n > 0 ? nl / n : NAN;
}

}  // namespace adfield
