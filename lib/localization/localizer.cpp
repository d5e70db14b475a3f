#include "localization/localizer.hpp"

namespace adfield {

Localized Localizer::update(const std::vector<Eigen::Vector2d>& points, const Pose2& odom) {
  Localized out;
  const Pose2 guess = map_odom_ * odom;
  out.icp = m_.match(points, guess);
  if (out.icp.usable) {
    out.pose = out.icp.pose;
    map_odom_ = out.icp.pose * odom.inverse();
  } else {
    out.pose = guess;
    out.fallback = true;
  }
  out.map_odom = map_odom_;
  return out;
}

}  // namespace adfield
