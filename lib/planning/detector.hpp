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
  /// Beyond the source: settled when the mean gradient over a full window is within +-epsilon
  /// while the mean z is at least z_lost but below z_min (the controller has stopped at a plume
  /// too weak to detect); the full planner then searches elsewhere, as when lost. false: it stays.
  bool search_when_settled = true;

  void validate(const char* where) const;
};

class StationaryDetector {
 public:
  explicit StationaryDetector(const DetectorParams& p);
  /// Adds one state; true when the last W states are stationary.
  bool add(double z, const Vec2& g);
  /// True when the last W states (a full window) have mean z below z_lost.
  bool lost() const;
  /// True when the last W states (a full window) have mean z in [z_lost, z_min) and both mean
  /// gradient components within +-epsilon: stationary, but below the detection threshold.
  bool settled() const;
  void reset();

 private:
  DetectorParams p_;
  std::deque<Eigen::Vector3d> buf_;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
};

}  // namespace adfield
