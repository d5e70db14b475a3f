#include "common/errors.hpp"

#include <cmath>
#include <cstdio>

namespace adfield {

std::string fmt_num(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", value);
  return buf;
}

void require_finite(const char* where, const char* name, double value) {
  if (!std::isfinite(value))
    throw ParameterError(std::string(where) + ": " + name + " must be finite (got " + fmt_num(value) + ")");
}

void require_finite_nonnegative(const char* where, const char* name, double value) {
  if (!std::isfinite(value) || value < 0.0)
    throw ParameterError(std::string(where) + ": " + name + " must be finite and >= 0 (got " +
                         fmt_num(value) + ")");
}

void require_finite_positive(const char* where, const char* name, double value) {
  if (!std::isfinite(value) || value <= 0.0)
    throw ParameterError(std::string(where) + ": " + name + " must be finite and > 0 (got " +
                         fmt_num(value) + ")");
}

}  // namespace adfield
