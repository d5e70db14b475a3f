#include <Eigen/QR>
#include <catch2/catch.hpp>
#include <random>

#include "common/errors.hpp"
#include "estimation/rls.hpp"

using namespace adfield;

TEST_CASE("RLS matches batch least squares", "[estimation]") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  Rls rls(3, 0.0, 1e8);
  Eigen::MatrixXd A(200, 3);
  Eigen::VectorXd y(200);
  for (int i = 0; i < 200; ++i) {
    A.row(i) << n(rng), n(rng), 1.0 + 0.1 * n(rng);
    y(i) = A.row(i).dot(Eigen::Vector3d(1.5, -0.7, 0.3)) + 0.05 * n(rng);
    rls.update(A.row(i).transpose(), y(i));
  }
  const Eigen::VectorXd batch = A.colPivHouseholderQr().solve(y);
  // A prior variance of 1e8 perturbs the batch solution by ~1e-8 relative.
  CHECK((rls.estimate() - batch).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((rls.estimate() - Eigen::Vector3d(1.5, -0.7, 0.3)).cwiseAbs().maxCoeff() < 0.05);
  CHECK(rls.updates() == 200);
  CHECK_THROWS_AS(Rls(1, 0.0, 1.0, 1.5), ParameterError);
  CHECK_THROWS_AS(Rls(0, 0.0, 1.0), ParameterError);
}
