#pragma once
// The stationary-state detector (the source's Alg. 1): moving means of the filter's z_c,
// dz/dx and dz/dy over the last W states; stationary when the mean z >= z_min and both mean
// gradient components are within +-epsilon.
#include <deque>

#include "field/types.hpp"

namespace adfield {

struct DetectorParams {
  int window = 30;        ///< W, states
  double z_min = 13.0;    ///< concentration
  double epsilon = 0.3;   ///< concentration / length

  void validate(const char* where) const;
};

class StationaryDetector {
 public:
  explicit StationaryDetector(const DetectorParams& p);
  /// Adds one state; true when the last W states are stationary.
  bool add(double z, const Vec2& g);
  void reset();

 private:
  DetectorParams p_;
  std::deque<Eigen::Vector3d> buf_;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
};

}  // namespace adfield
