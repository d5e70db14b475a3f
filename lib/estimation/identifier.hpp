#pragma once
// Identification of theta and v from the formation's measurements (docs/estimation.md).
//  * source (the thesis' eq. 8): RLS for theta on y_k = (z(r_c^k, k+1) - z(r_c^k, k)) / ts with
//    regressor L_k, z and L from the filter; z(r_c^k, k+1), the value at the old centre one step
//    later, comes from the filter at the new centre by a second-order Taylor step back.
//  * joint (beyond the source): RLS for [theta, vx, vy] on the same y_k with regressor
//    [L_k, -dz/dx_k, -dz/dy_k], the PDE dz/dt = theta L - v.grad z at the old centre.
// Only steps at rest are used by default: measured on field-1 without noise, a step that moves
// the formation carries a y error of rms 0.8 (the Taylor step back over a cell, against a plume
// only about two formation sizes wide), against ~0.03 at rest.
// The filter's prediction uses the current estimates, so y depends on them; identify_history()
// therefore re-runs the filter over the recorded measurements with the latest estimates, a few
// fixed-point passes (the map from assumed to estimated theta has slope ~0.25 on field-1).
#include <Eigen/Core>
#include <array>
#include <vector>

#include "estimation/kalman.hpp"
#include "estimation/rls.hpp"
#include "estimation/track.hpp"
#include "field/types.hpp"

namespace adfield {

struct IdentifierParams {
  double theta0 = 0.0;       ///< prior of theta in both RLS
  double p0 = 100.0;         ///< prior variance
  double forgetting = 1.0;   ///< RLS forgetting factor
  double move_weight = 0.0;  ///< weight of a step that moved the formation (a step at rest weighs 1)
  int warmup = 20;           ///< filter steps ignored before the first sample
  int passes = 3;            ///< fixed-point passes of identify_history
  double theta_max = 50.0;   ///< theta assumed by the filter is clamped to [0, theta_max]

  void validate(const char* where) const;
};

class Identifier {
 public:
  Identifier(const IdentifierParams& params, double ts);
  /// Adds step k+1 (the snapshot at the centre reached by moving delta from step k's centre).
  void add(const FilterSnapshot& at_k, const FilterSnapshot& at_k1, const Vec2& delta);
  double theta_source() const { return source_.estimate()(0); }
  double theta_joint() const { return joint_.estimate()(0); }
  Vec2 v_joint() const { return Vec2(joint_.estimate()(1), joint_.estimate()(2)); }
  const Rls& joint() const { return joint_; }
  const Rls& source() const { return source_; }
  int samples() const { return joint_.updates(); }

 private:
  IdentifierParams params_;
  double ts_;
  Rls source_;
  Rls joint_;
  int seen_ = 0;
};

struct Estimates {
  double theta_source = 0.0;
  double theta_joint = 0.0;
  Vec2 v_joint = Vec2::Zero();
  int samples = 0;
};

/// Re-runs the filter over the track (its measurements and moves) with the assumed (theta, v) and identifies; repeats
/// params.passes times, each pass assuming the previous pass's estimates: with joint, the joint
/// theta and v (v only once min_samples_for_v samples back it; before that v = 0); otherwise the
/// source's theta and v_assumed unchanged (the source identifies v separately).
Estimates identify_history(const Track& h, const FilterParams& filter, const FormationParams& formation, double dx,
                           double ts, const IdentifierParams& params, double theta_assumed, const Vec2& v_assumed,
                           int min_samples_for_v, bool joint = true);

}  // namespace adfield
