#include "estimation/identifier.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/errors.hpp"

namespace adfield {

void IdentifierParams::validate(const char* where) const {
  require_finite(where, "theta0", theta0);
  require_finite_positive(where, "identifier p0", p0);
  if (!(forgetting > 0.0 && forgetting <= 1.0))
    throw ParameterError(std::string(where) + ": forgetting must be in (0, 1] (got " + fmt_num(forgetting) + ")");
  require_finite_nonnegative(where, "move_weight", move_weight);
  require_finite_positive(where, "theta_max", theta_max);
  if (warmup < 0 || passes < 1) throw ParameterError(std::string(where) + ": need warmup >= 0 and passes >= 1");
}

Identifier::Identifier(const IdentifierParams& params, double ts)
    : params_(params),
      ts_(ts),
      source_(1, params.theta0, params.p0, params.forgetting),
      joint_(3, 0.0, params.p0, params.forgetting) {
  params.validate("Identifier");
  require_finite_positive("Identifier", "ts", ts);
}

void Identifier::add(const FilterSnapshot& at_k, const FilterSnapshot& at_k1, const Vec2& delta) {
  if (++seen_ <= params_.warmup) return;
  const double w = delta.squaredNorm() > 0.0 ? params_.move_weight : 1.0;
  if (w <= 0.0) return;
  const double sw = std::sqrt(w);  // weighted least squares: scale the regressor and the target
  const double z_old_next = at_k1.z - at_k1.g.dot(delta) + 0.5 * delta.dot(at_k1.hess * delta);
  const double y = sw * (z_old_next - at_k.z) / ts_;
  Eigen::VectorXd phi1(1);
  phi1 << sw * at_k.L();
  source_.update(phi1, y);
  Eigen::VectorXd phi3(3);
  phi3 << sw * at_k.L(), -sw * at_k.g.x(), -sw * at_k.g.y();
  joint_.update(phi3, y);
}

Estimates identify_history(const Track& h, const FilterParams& filter, const FormationParams& formation, double dx,
                           double ts, const IdentifierParams& params, double theta_assumed, const Vec2& v_assumed,
                           int min_samples_for_v, bool joint) {
  Estimates e;
  double theta = std::clamp(theta_assumed, 0.0, params.theta_max);
  Vec2 v = v_assumed;
  for (int pass = 0; pass < params.passes; ++pass) {
    CooperativeKF kf(filter, formation, dx);
    Identifier id(params, ts);
    FilterSnapshot prev;
    for (size_t k = 0; k < h.measurements.size(); ++k) {
      if (k == 0) {
        kf.init(h.measurements[0]);
      } else {
        kf.predict(h.delta[k], ts, theta, v);
        kf.update(h.measurements[k]);
      }
      const FilterSnapshot now{kf.value(), kf.gradient(), kf.hessian()};
      if (k > 0) id.add(prev, now, h.delta[k]);
      prev = now;
    }
    e = Estimates{id.theta_source(), id.theta_joint(), id.v_joint(), id.samples()};
    if (joint) {
      theta = std::clamp(e.theta_joint, 0.0, params.theta_max);
      v = e.samples >= min_samples_for_v ? e.v_joint : Vec2::Zero();
    } else {
      theta = std::clamp(e.theta_source, 0.0, params.theta_max);
    }
  }
  return e;
}

}  // namespace adfield
