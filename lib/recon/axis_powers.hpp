#pragma once
// One axis's propagator powers at a theta and the component of v along the axis: in closed form
// (axis_kernel.hpp) where it holds, else the one-step propagator and its binary powers
// (factor_vectors.hpp). Kept across the fit subsets' problems (SubsetProblem) and the smoother's
// solves: they depend on the grid, ts and those two numbers only, not on the measurements, so the
// polish's stencil at the search's optimum, a Laplace covariance at the parameters in use made
// again at a later step, and the coarse grid of starts asked again before identification make
// none of them again. The most recently used are kept, within a byte budget.
#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "field/types.hpp"
#include "recon/axis_kernel.hpp"
#include "recon/factor_vectors.hpp"

namespace adfield {

struct AxisPowers {
  double theta, v;                    ///< the parameters they are for
  std::optional<AxisKernel> kernel;   ///< the closed form, where it holds (cell Peclet number < 2)
  Eigen::MatrixXd step;               ///< else exp(ts L) of the axis (Propagator::row_step / col_step)
  std::vector<Eigen::MatrixXd> bins;  ///< and step^(2^j), extended as far as a caller needs
  std::size_t bytes() const;

  /// The axis's powers at fp (rows: the row axis, with v_x; else the columns, v_y), in closed form
  /// where it holds unless closed_form is false. Throws as Propagator does.
  static AxisPowers make(const Grid& g, double ts, bool rows, const FieldParams& fp, bool closed_form = true);
  /// The factor vectors of keys into columns [0, keys.size()) of out (n rows; fill_factors).
  void fill(const std::vector<FactorKey>& keys, int n, Eigen::Ref<Eigen::MatrixXd> out);
  /// A^k.
  Eigen::MatrixXd power(int k);
};

class AxisPowersCache {
 public:
  static constexpr std::size_t kDefaultBudget = std::size_t(24) << 20;
  explicit AxisPowersCache(std::size_t budget_bytes = kDefaultBudget, bool closed_form = true)
      : budget_(budget_bytes), closed_form_(closed_form) {}
  /// The row axis's (rows) or column axis's powers at fp: a kept entry for the same theta and
  /// v component (bit for bit), else a new one with the step only. Throws as Propagator does.
  std::shared_ptr<AxisPowers> get(const Grid& g, double ts, bool rows, const FieldParams& fp);
  int hits() const { return hits_; }
  int misses() const { return misses_; }

 private:
  std::size_t budget_;
  bool closed_form_;
  std::vector<std::shared_ptr<AxisPowers>> kept_[2];  // rows, columns; least recently used first
  int hits_ = 0, misses_ = 0;
  void trim();
};

}  // namespace adfield
