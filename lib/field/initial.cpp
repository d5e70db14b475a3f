#include "field/initial.hpp"

#include <cmath>
#include <string>

#include "common/errors.hpp"
#include "field/solver.hpp"

namespace adfield {

void Blob::validate(const char* where) const {
  require_finite(where, "blob row", row);
  require_finite(where, "blob col", col);
  require_finite(where, "blob amplitude", amplitude);
  require_finite_positive(where, "blob sigma_row", sigma_row);
  require_finite_positive(where, "blob sigma_col", sigma_col);
}

Frame gaussian_blobs(const Grid& grid, const std::vector<Blob>& blobs) {
  grid.validate("gaussian_blobs");
  Frame z = Frame::Zero(grid.rows, grid.cols);
  for (const Blob& b : blobs) {
    b.validate("gaussian_blobs");
    for (int r = 0; r < grid.rows; ++r) {
      const double er = (r - b.row) * (r - b.row) / (2.0 * b.sigma_row * b.sigma_row);
      for (int c = 0; c < grid.cols; ++c) {
        const double ec = (c - b.col) * (c - b.col) / (2.0 * b.sigma_col * b.sigma_col);
        z(r, c) += b.amplitude * std::exp(-(er + ec));
      }
    }
  }
  apply_dirichlet(z);
  return z;
}

Frame resample_bilinear(const Frame& src, int rows, int cols) {
  if (src.rows() < 1 || src.cols() < 1) throw ParameterError("resample_bilinear: empty source array");
  if (src.rows() == rows && src.cols() == cols) return src;
  Frame out(rows, cols);
  const auto coord = [](int i, int n_out, Eigen::Index n_in, Eigen::Index& i0, double& w) {
    const double s = n_out > 1 ? double(i) * double(n_in - 1) / double(n_out - 1) : 0.0;
    i0 = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(s)), std::max<Eigen::Index>(n_in - 2, 0));
    w = n_in > 1 ? s - double(i0) : 0.0;
  };
  for (int r = 0; r < rows; ++r) {
    Eigen::Index r0;
    double wr;
    coord(r, rows, src.rows(), r0, wr);
    const Eigen::Index r1 = std::min<Eigen::Index>(r0 + 1, src.rows() - 1);
    for (int c = 0; c < cols; ++c) {
      Eigen::Index c0;
      double wc;
      coord(c, cols, src.cols(), c0, wc);
      const Eigen::Index c1 = std::min<Eigen::Index>(c0 + 1, src.cols() - 1);
      out(r, c) =
          (1 - wr) * ((1 - wc) * src(r0, c0) + wc * src(r0, c1)) + wr * ((1 - wc) * src(r1, c0) + wc * src(r1, c1));
    }
  }
  return out;
}

}  // namespace adfield
