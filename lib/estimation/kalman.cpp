#include "estimation/kalman.hpp"

#include <Eigen/Cholesky>

#include "common/errors.hpp"

namespace adfield {

void FilterParams::validate(const char* where) const {
  require_finite_nonnegative(where, "sigma", sigma);
  for (double q : {q_value, q_gradient, q_hessian, q_hessian_move})
    require_finite_nonnegative(where, "filter noise", q);
  for (double p : {p0_value, p0_gradient, p0_hessian}) require_finite_positive(where, "filter initial variance", p);
}

CooperativeKF::CooperativeKF(const FilterParams& params, const FormationParams& formation, double dx)
    : params_(params), offsets_(robot_offsets(formation, dx)) {
  params.validate("CooperativeKF");
  formation.validate("CooperativeKF");
  for (int i = 0; i < 4; ++i) {
    const Vec2& d = offsets_[static_cast<size_t>(i)];
    // p_i = z_c + d.g + 1/2 d^T Hess d + n_i (eq. of the cooperative filter, second order).
    H_.row(i) << 1.0, d.x(), d.y(), 0.5 * d.x() * d.x(), d.x() * d.y(), 0.5 * d.y() * d.y();
  }
  // sigma = 0 would make S singular when P collapses; a floor of 1e-6 keeps it invertible.
  const double s = std::max(params.sigma, 1e-6);
  R_ = s * s * Eigen::Matrix4d::Identity();
}

Eigen::Matrix2d CooperativeKF::hessian() const {
  Eigen::Matrix2d h;
  h << s_(3), s_(4), s_(4), s_(5);
  return h;
}

void CooperativeKF::init(const std::array<double, 4>& p) {
  const double a = offsets_[3].x();
  // Corner differences are exact for a quadratic field: robots 2,3 sit at +a rows, 1,3 at +a cols.
  s_.setZero();
  s_(0) = 0.25 * (p[0] + p[1] + p[2] + p[3]);
  s_(1) = ((p[2] + p[3]) - (p[0] + p[1])) / (4.0 * a);
  s_(2) = ((p[1] + p[3]) - (p[0] + p[2])) / (4.0 * a);
  s_(4) = (p[0] - p[1] - p[2] + p[3]) / (4.0 * a * a);
  P_.setZero();
  P_.diagonal() << params_.p0_value, params_.p0_gradient, params_.p0_gradient, params_.p0_hessian, params_.p0_hessian,
      params_.p0_hessian;
}

void CooperativeKF::predict(const Vec2& delta, double ts, double theta, const Vec2& v) {
  // Over one step the field is carried by ts v and diffuses: z(r, t + ts) = z(r - ts v, t) + ts theta L,
  // so at the new centre, m = delta - ts v from the old centre in the carried frame:
  //   z' = z + m.g + 1/2 m^T Hess m + ts theta (Hxx + Hyy)
  //   g' = g + Hess m
  //   Hess' = Hess
  const Vec2 m = delta - ts * v;
  Mat F = Mat::Identity();
  F(0, 1) = m.x();
  F(0, 2) = m.y();
  F(0, 3) = 0.5 * m.x() * m.x() + ts * theta;
  F(0, 4) = m.x() * m.y();
  F(0, 5) = 0.5 * m.y() * m.y() + ts * theta;
  F(1, 3) = m.x();
  F(1, 4) = m.y();
  F(2, 4) = m.x();
  F(2, 5) = m.y();
  s_ = F * s_;
  const double qh = params_.q_hessian + params_.q_hessian_move * delta.squaredNorm();
  Vec q;
  q << params_.q_value, params_.q_gradient, params_.q_gradient, qh, qh, qh;
  P_ = F * P_ * F.transpose();
  P_.diagonal() += q;
}

void CooperativeKF::update(const std::array<double, 4>& p) {
  Eigen::Vector4d y;
  for (int i = 0; i < 4; ++i) y(i) = p[static_cast<size_t>(i)];
  const Eigen::Vector4d innov = y - H_ * s_;
  const Eigen::Matrix4d S = H_ * P_ * H_.transpose() + R_;
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(S);
  const Eigen::Matrix<double, N, 4> K = ldlt.solve(H_ * P_).transpose();  // P H^T S^-1
  s_ += K * innov;
  // Joseph form keeps P symmetric positive definite under round-off.
  const Mat IKH = Mat::Identity() - K * H_;
  P_ = IKH * P_ * IKH.transpose() + K * R_ * K.transpose();
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: transpose() aliases P_
}

double laplacian_from_robots(const std::array<double, 4>& p, double z_c, double dr2) {
  return (p[0] + p[1] + p[2] + p[3] - 4.0 * z_c) / dr2;
}

}  // namespace adfield
