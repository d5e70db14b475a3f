#pragma once
// What the formation has recorded up to now, one entry per step: where the centre was and the move
// into it (length units), the four measurements and the filter's local quadratic model. Every
// window estimator of theta and v (estimators.hpp) reads a range of it; the RLS estimators
// (identifier.hpp) re-run the filter over its measurements and moves.
#include <Eigen/Core>
#include <array>
#include <vector>

#include "field/types.hpp"

namespace adfield {

/// The filter's local quadratic model at the centre at one step.
struct FilterSnapshot {
  double z = 0.0;                                  ///< z_c from the filter
  Vec2 g = Vec2::Zero();                           ///< gradient
  Eigen::Matrix2d hess = Eigen::Matrix2d::Zero();  ///< Hessian
  double L() const { return hess.trace(); }
};

struct Track {
  std::vector<Vec2> centre;                         ///< formation centre at step k, length units
  std::vector<Vec2> delta;                          ///< the move into step k, length units (delta[0] = 0)
  std::vector<std::array<double, 4>> measurements;  ///< p_i(k), robots in robot_cells order
  std::vector<FilterSnapshot> filter;               ///< filter posterior at step k

  int size() const { return static_cast<int>(centre.size()); }
  void push(const Vec2& c, const Vec2& d, const std::array<double, 4>& p, const FilterSnapshot& f) {
    centre.push_back(c);
    delta.push_back(d);
    measurements.push_back(p);
    filter.push_back(f);
  }
};

}  // namespace adfield
