#pragma once
// The prior fit (smoother.hpp): the prior's length l, amplitude a, model error tau and memory
// lambda that maximise the fit subset's log marginal likelihood under the current theta, v.
#include <Eigen/Core>

#include "recon/smoother_params.hpp"
#include "recon/subset.hpp"

namespace adfield {

struct PriorSearch {
  SmootherPrior prior;  ///< the best point found (tau, lambda unchanged unless fitted)
  double lml = 0;       ///< its log likelihood per measurement of the subset
  int evaluations = 0;
};

/// Pattern search in (log l, log a[, log tau][, log lambda]) within the bounds of params, from current; the
/// first fit (first) searches widely, later ones near the last answer. U, W: the factor vectors
/// (columns indexed by the subset's rf, cf) under the current theta, v; sigma the sensor noise.
PriorSearch fit_prior(const FitSubset& s, const Eigen::MatrixXd& U, const Eigen::MatrixXd& W, double sigma,
                      const SmootherParams& params, const SmootherPrior& current, bool first);

}  // namespace adfield
