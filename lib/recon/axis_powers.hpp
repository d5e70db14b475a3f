#pragma once
// One axis's one-step propagator and its binary powers (factor_vectors.hpp) at a theta and the
// component of v along the axis, kept across the fit subsets' problems (SubsetProblem). They
// depend on the grid, ts and those two numbers only, not on the measurements: the polish's
// stencil at the search's optimum, a Laplace covariance at the parameters in use made again at a
// later step, and the coarse grid of starts asked again before identification square none of
// them again. The most recently used are kept, within a byte budget.
#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "field/types.hpp"

namespace adfield {

struct AxisPowers {
  double theta, v;                    ///< the parameters they are for
  Eigen::MatrixXd step;               ///< exp(ts L) of the axis (Propagator::row_step / col_step)
  std::vector<Eigen::MatrixXd> bins;  ///< step^(2^j), extended as far as a caller needs
  std::size_t bytes() const;
};

class AxisPowersCache {
 public:
  explicit AxisPowersCache(std::size_t budget_bytes = std::size_t(24) << 20) : budget_(budget_bytes) {}
  /// The row axis's (rows) or column axis's powers at fp: a kept entry for the same theta and
  /// v component (bit for bit), else a new one with the step only. Throws as Propagator does.
  std::shared_ptr<AxisPowers> get(const Grid& g, double ts, bool rows, const FieldParams& fp);
  int hits() const { return hits_; }
  int misses() const { return misses_; }

 private:
  std::size_t budget_;
  std::vector<std::shared_ptr<AxisPowers>> kept_[2];  // rows, columns; least recently used first
  int hits_ = 0, misses_ = 0;
  void trim();
};

}  // namespace adfield
