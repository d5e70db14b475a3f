#include "recon/reconstruction.hpp"

#include <string>

#include "common/errors.hpp"

namespace adfield {

Frame view_scope_estimate(const CooperativeKF& kf, const FormationParams& f, double dx) {
  const int n = f.view_size(), h = f.h_cells;
  const Vec2 g = kf.gradient();
  const Eigen::Matrix2d H = kf.hessian();
  const double z = kf.value();
  Frame patch(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double a = (i - h) * dx, b = (j - h) * dx;
      patch(i, j) = z + g.x() * a + g.y() * b + 0.5 * H(0, 0) * a * a + H(0, 1) * a * b + 0.5 * H(1, 1) * b * b;
    }
  return patch;
}

Frame view_scope_oracle(const Eigen::Ref<const Frame>& z, const FormationParams& f, Cell c) {
  const int n = f.view_size(), h = f.h_cells;
  return z.block(c.row - h, c.col - h, n, n);
}

double mapping_error(const Eigen::Ref<const Frame>& z, const Frame& z_hat) { return (z - z_hat).abs().sum(); }

Reconstruction::Reconstruction(const Grid& grid, double ts, const FormationParams& formation)
    : grid_(grid),
      ts_(ts),
      formation_(formation),
      z_hat_(Frame::Zero(grid.rows, grid.cols)),
      solver_(grid, FieldParams{0.0, Vec2::Zero()}, ts) {}

void Reconstruction::propagate(double theta, const Vec2& v) {
  const FieldParams p{theta, v};
  if (p.theta != solver_.params().theta || p.v != solver_.params().v) solver_ = Solver(grid_, p, ts_);
  solver_.step(z_hat_);
  solver_steps_ += solver_.substeps();
}

void Reconstruction::insert(Cell c, const Frame& patch) {
  const int n = formation_.view_size(), h = formation_.h_cells;
  if (patch.rows() != n || patch.cols() != n) throw ParameterError("Reconstruction: patch has the wrong size");
  if (!formation_inside(grid_, formation_, c))
    throw ParameterError("Reconstruction: view scope at (" + std::to_string(c.row) + ", " + std::to_string(c.col) +
                         ") leaves the grid");
  z_hat_.block(c.row - h, c.col - h, n, n) = patch;
}

void Reconstruction::advance(int k, double theta, const Vec2& v, Cell centre, const Frame& patch) {
  if (k != last_step() + 1)
    throw ParameterError("Reconstruction::advance: step " + std::to_string(k) + " after " +
                         std::to_string(last_step()));
  if (k > 0) propagate(theta, v);
  insert(centre, patch);
  centres_.push_back(centre);
  patches_.push_back(patch);
}

void Reconstruction::rerun(double theta, const Vec2& v) {
  z_hat_.setZero();
  for (size_t k = 0; k < centres_.size(); ++k) {
    if (k > 0) propagate(theta, v);
    insert(centres_[k], patches_[k]);
  }
}

}  // namespace adfield
