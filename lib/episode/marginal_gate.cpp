#include "episode/marginal_gate.hpp"

#include <algorithm>
#include <cmath>

#include "common/errors.hpp"

namespace adfield {

double MarginalGate::distance(const FieldParams& a, const FieldParams& b, const Eigen::Vector3d& sd) {
  const Eigen::Vector3d d(a.theta - b.theta, a.v.x() - b.v.x(), a.v.y() - b.v.y());
  return (d.cwiseAbs().array() / (std::sqrt(2.0) * sd.array().max(1e-12))).maxCoeff();
}

void MarginalGate::judge(WindowEstimate& e, double gain, const SdFn& sd) {
  if (!(gain >= kMargin)) {
    e.reason = "log likelihood " + fmt_num(gain) + " nats above the parameters in use, need " + fmt_num(kMargin);
    return;
  }
  const FieldParams p{e.theta, e.v};
  if (accepted_) {
    const double d = distance(p, *accepted_, accepted_sd_);
    if (d > kContradiction && !(held_ && distance(p, *held_, accepted_sd_) <= kContradiction)) {
      held_ = p;
      e.reason = "contradicts the accepted estimate by " + fmt_num(d) +
                 " standard errors: held until the next estimate confirms it";
      return;
    }
  }
  accepted_ = p;
  accepted_sd_ = sd(p);
  held_.reset();
  e.accepted = true;
}

}  // namespace adfield
