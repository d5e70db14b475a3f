#pragma once
// Field reconstruction from the formation's view-scope estimates (DESIGN "The planner" item 6):
// z_hat(., 0) = 0; each step propagate z_hat with the current (theta_hat, v_hat) by lib/field's
// solver, then overwrite the view scope Gamma(k) with its estimate. rerun() replays the whole
// history from k = 0 with new parameters (when v_hat is first identified and when the estimates
// move materially, episode.cpp).
#include <vector>

#include "estimation/kalman.hpp"
#include "field/solver.hpp"
#include "sensing/formation.hpp"

namespace adfield {

/// How the view scope is filled: from the four measurements and the filter (default), or with
/// the true field (the source's "view-scope values are known" assumption).
enum class ViewScopeMode { estimate, oracle };

/// Second-order Taylor patch (2h+1)^2 around the centre from the filter:
/// z_c + g.d + 1/2 d^T Hess d from the filter's local quadratic model.
Frame view_scope_estimate(const CooperativeKF& kf, const FormationParams& f, double dx);
/// The true field over the view scope.
Frame view_scope_oracle(const Eigen::Ref<const Frame>& z, const FormationParams& f, Cell centre);

/// e_M = sum over cells |z - z_hat|.
double mapping_error(const Eigen::Ref<const Frame>& z, const Frame& z_hat);

class Reconstruction {
 public:
  Reconstruction(const Grid& grid, double ts, const FormationParams& formation);

  /// Step k: propagate z_hat from k-1 with (theta, v) when k > 0, then write patch over the view
  /// scope at centre. Steps must come in order 0, 1, 2, ...
  void advance(int k, double theta, const Vec2& v, Cell centre, const Frame& patch);
  /// Recomputes z_hat(0..k_last) from the stored patches with (theta, v).
  void rerun(double theta, const Vec2& v);
  const Frame& estimate() const { return z_hat_; }
  int last_step() const { return static_cast<int>(centres_.size()) - 1; }
  /// Sub-steps actually run by the solver so far (for timing reports).
  long long solver_steps() const { return solver_steps_; }

 private:
  void propagate(double theta, const Vec2& v);
  void insert(Cell centre, const Frame& patch);

  Grid grid_;
  double ts_;
  FormationParams formation_;
  Frame z_hat_;
  std::vector<Cell> centres_;
  std::vector<Frame> patches_;
  Solver solver_;
  long long solver_steps_ = 0;
};

}  // namespace adfield
