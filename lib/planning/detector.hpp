#pragma once
// The stationary-state detector (the source's Alg. 1): moving means of the filter's z_c,
// dz/dx and dz/dy over the last W states; stationary when the mean z >= z_min and both mean
// gradient components are within +-epsilon.
#include <deque>

#include "field/types.hpp"

namespace adfield {

struct DetectorParams {
  int window = 30;       ///< W, states
  double z_min = 13.0;   ///< concentration
  double epsilon = 0.3;  ///< concentration / length
  /// Beyond the source: lost when the mean z over a full window stays below this (no plume in
  /// view, nothing for the controller to climb); the full planner then searches elsewhere.
  double z_lost = 1.0;

  void validate(const char* where) const;
};

class StationaryDetector {
 public:
  explicit StationaryDetector(const DetectorParams& p);
  /// Adds one state; true when the last W states are stationary.
  bool add(double z, const Vec2& g);
  /// True when the last W states (a full window) have mean z below z_lost.
  bool lost() const;
  void reset();

 private:
  DetectorParams p_;
  std::deque<Eigen::Vector3d> buf_;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
};

}  // namespace adfield
