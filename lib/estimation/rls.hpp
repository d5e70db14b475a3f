#pragma once
// Recursive least squares y = phi^T beta + e, with an optional forgetting factor.
#include <Eigen/Core>

namespace adfield {

class Rls {
 public:
  /// n parameters, prior estimate beta0 with covariance p0 * I, forgetting factor lambda in (0, 1].
  Rls(int n, double beta0, double p0, double lambda = 1.0);
  void update(const Eigen::VectorXd& phi, double y);
  const Eigen::VectorXd& estimate() const { return beta_; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  int updates() const { return updates_; }

 private:
  Eigen::VectorXd beta_;
  Eigen::MatrixXd P_;
  double lambda_;
  int updates_ = 0;
};

}  // namespace adfield
