#include "planning/detector.hpp"

#include <cmath>
#include <string>

#include "common/errors.hpp"

namespace adfield {

void DetectorParams::validate(const char* where) const {
  require_at_least(where, "detector-window", window, 1);
  require_finite(where, "detector-zmin", z_min);
  require_finite_nonnegative(where, "detector-eps", epsilon);
  require_finite(where, "detector-zlost", z_lost);
}

StationaryDetector::StationaryDetector(const DetectorParams& p) : p_(p) { p.validate("StationaryDetector"); }

bool StationaryDetector::add(double z, const Vec2& g) {
  const Eigen::Vector3d s(z, g.x(), g.y());
  buf_.push_back(s);
  sum_ += s;
  if (static_cast<int>(buf_.size()) > p_.window) {
    sum_ -= buf_.front();
    buf_.pop_front();
  }
  if (static_cast<int>(buf_.size()) < p_.window) return false;
  const Eigen::Vector3d mean = sum_ / p_.window;
  return mean(0) >= p_.z_min && std::abs(mean(1)) <= p_.epsilon && std::abs(mean(2)) <= p_.epsilon;
}

bool StationaryDetector::lost() const {
  return static_cast<int>(buf_.size()) == p_.window && sum_(0) / p_.window < p_.z_lost;
}

bool StationaryDetector::settled() const {
  if (static_cast<int>(buf_.size()) != p_.window) return false;
  const Eigen::Vector3d mean = sum_ / p_.window;
  return mean(0) >= p_.z_lost && mean(0) < p_.z_min && std::abs(mean(1)) <= p_.epsilon &&
         std::abs(mean(2)) <= p_.epsilon;
}

void StationaryDetector::reset() {
  buf_.clear();
  sum_.setZero();
}

}  // namespace adfield
