#pragma once
// What the formation has recorded up to now, one entry per step: where the centre was (length
// units), the four measurements and the filter's local quadratic model. Every window estimator
// of theta and v (estimators.hpp) reads a range of it.
#include <array>
#include <vector>

#include "estimation/identifier.hpp"
#include "field/types.hpp"

namespace adfield {

struct Track {
  std::vector<Vec2> centre;                          ///< formation centre at step k, length units
  std::vector<std::array<double, 4>> measurements;   ///< p_i(k), robots in robot_cells order
  std::vector<FilterSnapshot> filter;                ///< filter posterior at step k

  int size() const { return static_cast<int>(centre.size()); }
  void push(const Vec2& c, const std::array<double, 4>& p, const FilterSnapshot& f) {
    centre.push_back(c);
    measurements.push_back(p);
    filter.push_back(f);
  }
};

}  // namespace adfield
