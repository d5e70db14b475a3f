#include "estimation/rls.hpp"

#include "common/errors.hpp"

namespace adfield {

Rls::Rls(int n, double beta0, double p0, double lambda)
    : beta_(Eigen::VectorXd::Constant(n, beta0)), P_(p0 * Eigen::MatrixXd::Identity(n, n)), lambda_(lambda) {
  if (n < 1) throw ParameterError("Rls: need at least one parameter");
  require_finite_positive("Rls", "p0", p0);
  if (!(lambda > 0.0 && lambda <= 1.0))
    throw ParameterError("Rls: forgetting factor must be in (0, 1] (got " + fmt_num(lambda) + ")");
}

void Rls::update(const Eigen::VectorXd& phi, double y) {
  const Eigen::VectorXd Pphi = P_ * phi;
  const double denom = lambda_ + phi.dot(Pphi);
  const Eigen::VectorXd k = Pphi / denom;
  beta_ += k * (y - phi.dot(beta_));
  P_ = (P_ - k * Pphi.transpose()) / lambda_;
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: transpose() aliases P_
  ++updates_;
}

}  // namespace adfield
