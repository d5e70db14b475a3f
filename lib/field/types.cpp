#include "field/types.hpp"

#include <string>

#include "common/errors.hpp"

namespace adfield {

void Grid::validate(const char* where) const {
  if (rows < 3 || cols < 3)
    throw ParameterError(std::string(where) + ": grid must be at least 3x3 cells (got " + std::to_string(rows) +
                         "x" + std::to_string(cols) + ")");
  require_finite_positive(where, "dx", dx);
}

void FieldParams::validate(const char* where) const {
  require_finite_nonnegative(where, "theta", theta);
  require_finite(where, "vx", v.x());
  require_finite(where, "vy", v.y());
}

}  // namespace adfield
