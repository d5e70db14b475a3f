#pragma once
// The fit subset (smoother.hpp): every q-th step's measurements, q the smallest that keeps at
// most a given number, and the log marginal likelihood of that subset. The prior fit, the
// marginal estimator and the parameter uncertainty all work on it, so their cost does not grow
// with the episode.
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "field/types.hpp"
#include "recon/axis_powers.hpp"
#include "recon/factor_vectors.hpp"

namespace adfield {

/// One measurement as the smoother holds it.
struct SmootherMeasurement {
  int k, rf, cf;  ///< step, row factor, column factor (indices into the factor tables)
  double y;
};

struct FitSubset {
  std::vector<int> subset;              ///< the measurements (indices)
  std::vector<int> rf, cf;              ///< their row and column factors, sorted and unique
  std::vector<int> lr, lc;              ///< each measurement's index into rf, cf
  std::vector<double> y;                ///< the measurements' values
  std::vector<int> k;                   ///< the measurements' steps
  std::vector<FactorKey> rkeys, ckeys;  ///< the (step, position) of rf's and cf's factors
  int size() const { return static_cast<int>(subset.size()); }
};

/// The subset's step stride for m measurements: q = max(1, ceil(m / max_measurements)).
int subset_stride(int m, int max_measurements);

/// Every q-th step's measurements, q = subset_stride(m, max_measurements); row_keys, col_keys:
/// the factor tables the measurements index.
FitSubset make_fit_subset(const std::vector<SmootherMeasurement>& meas, const std::vector<FactorKey>& row_keys,
                          const std::vector<FactorKey>& col_keys, int max_measurements);

/// log p(y_s) with S = a2 Pr[lr, lr] .* Pc[lc, lc] .* D + nv I over the subset (Pr, Pc: the Gram
/// matrices of rf's and cf's factor vectors; D[j, l] = exp(-|k_j - k_l| / memory), 1 at memory
/// 0); with alpha, also S^{-1} y_s. -inf when S is not positive definite.
double subset_likelihood(const FitSubset& s, const Eigen::MatrixXd& Pr, const Eigen::MatrixXd& Pc, double a2, double nv,
                         double memory, Eigen::MatrixXd* alpha);

/// The subset's problem under a fixed prior, for any theta and v.
class SubsetProblem {
 public:
  /// fr, fc: factors of the prior's kernels (interior rows, columns; kernel_factor, kernel.hpp:
  /// K = F F^T); a2 its variance; noise_var the measurement variance; memory its lambda (0:
  /// none); powers, when given, where each axis's propagator and binary powers are kept across
  /// problems (the same values, bit for bit). Holds references: the subset, the factors and the
  /// powers must outlive it, unchanged.
  SubsetProblem(const Grid& grid, double ts, const FitSubset& s, const Eigen::MatrixXd& fr, const Eigen::MatrixXd& fc,
                double a2, double noise_var, double memory, AxisPowersCache* powers = nullptr);
  /// log p(y_s | theta, v = fp): factor vectors from fp's propagator, S and its Cholesky factor;
  /// with mean, also the posterior mean at step k from the subset.
  double eval(const FieldParams& fp, int k = -1, Frame* mean = nullptr) const;
  /// eval(fp) that keeps each axis's Gram matrix: the row part depends on (theta, v_x) only, the
  /// column part on (theta, v_y) only, so points that share one (the Laplace covariance's
  /// coordinate steps: 6 row parts and 6 column parts for 10 points) compute it once. The same
  /// value, bit for bit. Keeps the 12 latest an axis.
  double eval_reusing(const FieldParams& fp);
  int measurements() const { return s_.size(); }

 private:
  // One axis's part of a likelihood at fp: its one-step propagator and binary powers, F^T V and
  // the Gram matrix V^T F F^T V of the subset's factor vectors V.
  struct Axis {
    std::shared_ptr<AxisPowers> powers;
    Eigen::MatrixXd FV, gram;
  };
  Axis axis(bool rows, const FieldParams& fp) const;
  struct AxisGram {
    double theta, v;
    Eigen::MatrixXd gram;
  };
  const Eigen::MatrixXd& axis_gram(bool rows, const FieldParams& fp);

  const Grid& grid_;
  double ts_;
  const FitSubset& s_;
  const Eigen::MatrixXd &fr_, &fc_;
  double a2_, nv_, memory_;
  AxisPowersCache* powers_;
  std::vector<AxisGram> row_grams_, col_grams_;
};

}  // namespace adfield
