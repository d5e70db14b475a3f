#pragma once
// Initial conditions: sums of Gaussian blobs, or a user's 2-D array resampled to the grid.
#include <vector>

#include "field/types.hpp"

namespace adfield {

/// A Gaussian blob A exp(-(dr^2/(2 sr^2) + dc^2/(2 sc^2))), centre and widths in cells.
struct Blob {
  double row = 0.0;
  double col = 0.0;
  double amplitude = 0.0;
  double sigma_row = 10.0;
  double sigma_col = 14.0;

  /// Throws ParameterError unless the centre and amplitude are finite and the widths > 0.
  void validate(const char* where) const;
};

/// Sum of blobs on the grid; the boundary ring is left at zero (the Dirichlet condition).
Frame gaussian_blobs(const Grid& grid, const std::vector<Blob>& blobs);

/// Bilinear resampling of src onto rows x cols, corner cells aligned (src(0,0) -> out(0,0),
/// src(R-1,C-1) -> out(rows-1,cols-1)). Returns src unchanged when shapes agree.
Frame resample_bilinear(const Frame& src, int rows, int cols);

}  // namespace adfield
