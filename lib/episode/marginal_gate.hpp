#pragma once
// When a marginal-likelihood estimate of theta, v is one (docs/recon.md, issue 19 item 3), beyond
// the shared bounds and the search box's wall (smoother_map.cpp):
// - its log likelihood must beat that of the parameters in use by a margin: an optimum no better
//   than what the map already uses is the data not telling, not an estimate;
// - once one was accepted, an estimate that contradicts it beyond their standard errors is held,
//   and accepted only when the next estimate confirms it.
#include <functional>
#include <optional>

#include <Eigen/Core>

#include "estimation/estimators.hpp"
#include "field/types.hpp"

namespace adfield {

class MarginalGate {
 public:
  /// Nats over the fit subset an estimate must gain on the parameters in use (a likelihood ratio
  /// of e^2 = 7.4).
  static constexpr double kMargin = 2.0;
  /// An estimate contradicts the accepted one when a coordinate differs by more than this many
  /// standard errors of the difference (sqrt(2) times the accepted one's Laplace sd, as it was
  /// when that one was accepted).
  static constexpr double kContradiction = 3.0;

  /// The Laplace standard deviations of (theta, vx, vy) at a point, from the data so far (called
  /// once for each accepted estimate).
  using SdFn = std::function<Eigen::Vector3d(const FieldParams&)>;

  /// Judges e (already within the bounds and off the search wall): gain is its log likelihood
  /// minus that of the parameters in use, over the same subset. Sets e.accepted, or e.reason.
  void judge(WindowEstimate& e, double gain, const SdFn& sd);
  bool any_accepted() const { return accepted_.has_value(); }

 private:
  /// The largest |a - b| over the coordinates, in standard errors of the difference.
  static double distance(const FieldParams& a, const FieldParams& b, const Eigen::Vector3d& sd);

  std::optional<FieldParams> accepted_, held_;
  Eigen::Vector3d accepted_sd_ = Eigen::Vector3d::Zero();
};

}  // namespace adfield
