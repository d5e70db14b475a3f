#include "field/types.hpp"

#include <string>

#include "common/errors.hpp"

namespace adfield {

void Grid::validate(const char* where) const {
  require_at_least(where, "rows", rows, 3);  // a grid of at least 3x3 cells
  require_at_least(where, "cols", cols, 3);
  require_finite_positive(where, "dx", dx);
}

void FieldParams::validate(const char* where) const {
  require_finite_nonnegative(where, "theta", theta);
  require_finite(where, "vx", v.x());
  require_finite(where, "vy", v.y());
}

}  // namespace adfield
