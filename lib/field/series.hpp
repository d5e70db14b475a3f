#pragma once
// A simulated field z[k][row][col], k = 0..steps, with the parameters that produced it.
#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <vector>

#include "field/types.hpp"

namespace adfield {

struct FieldSeries {
  std::string name;
  Grid grid;
  FieldParams params;
  double ts = 0.1;
  int steps = 0;
  std::vector<double> z;  ///< (steps+1) * rows * cols values, row-major [k][row][col]

  int frames() const { return steps + 1; }
  /// Frame k as a rows x cols row-major map (k clamped to 0..steps).
  Eigen::Map<const Frame> frame(int k) const {
    const int kk = std::clamp(k, 0, steps);
    const size_t n = static_cast<size_t>(grid.rows) * static_cast<size_t>(grid.cols);
    return Eigen::Map<const Frame>(z.data() + static_cast<size_t>(kk) * n, grid.rows, grid.cols);
  }
};

}  // namespace adfield
