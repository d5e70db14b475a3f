#pragma once
// Factor vectors of measurements (smoother.hpp): for a measurement at step k and position pos
// along one axis, u = (A^k)^T e, e the unit vector of the cell (or its two bilinear weights;
// cells on the boundary ring contribute nothing), A the axis's one-step propagator.
#include <vector>

#include <Eigen/Core>

namespace adfield {

struct FactorKey {
  int k;       ///< step
  double pos;  ///< position along the axis, cells (0 and n + 1 are the boundary ring)
};

/// A position's bilinear weights on the interior cells 1..n: cells i0 = floor(pos) and i0 + 1 with
/// weights 1 - w and w (w = pos - i0), those on the ring or of weight zero left out.
struct CellWeights {
  int count = 0;
  int cell[2] = {0, 0};
  double weight[2] = {0.0, 0.0};
};
CellWeights cell_weights(double pos, int n);

/// Writes the factor vectors of keys into columns [0, keys.size()) of out (n rows), as products
/// of the binary powers A^(2^j) over the bits of k. bins holds those powers (bins[0] = step) and
/// is filled as far as the largest k needs; pass the same vector again to reuse them. Batched:
/// for each bit, one matrix product over every factor whose step has that bit set.
void fill_factors(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, const std::vector<FactorKey>& keys,
                  int n, Eigen::Ref<Eigen::MatrixXd> out);

/// A^k from the binary powers (bins[0] = step, extended as far as k needs): the same products in
/// the same order as matrix_power(step, k), without squaring again what fill_factors squared.
Eigen::MatrixXd power_from_bins(std::vector<Eigen::MatrixXd>& bins, const Eigen::MatrixXd& step, int k);

}  // namespace adfield
