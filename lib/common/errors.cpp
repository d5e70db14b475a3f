#include "common/errors.hpp"

#include <cmath>
#include <cstdio>
#include <new>

namespace adfield {

Error current_error(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const Error& err) {
    return err;
  } catch (const std::bad_alloc&) {
    return Error(ExitCode::parameter,
                 "out of memory: the run needs more than this machine can give (smaller inputs, fewer --threads, or "
                 "a lower --max-memory-gib to refuse such runs up front)");
  } catch (const std::exception& err) {
    return Error(ExitCode::failure, std::string("internal error: ") + err.what());
  } catch (...) {
    return Error(ExitCode::failure, "internal error: an exception of unknown type");
  }
}

std::string fmt_num(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", value);
  return buf;
}

void require_finite(const char* where, const char* name, double value) {
  if (!std::isfinite(value)) throw ParameterError(where, name, "must be finite (got " + fmt_num(value) + ")");
}

void require_finite_nonnegative(const char* where, const char* name, double value) {
  if (!std::isfinite(value) || value < 0.0)
    throw ParameterError(where, name, "must be finite and >= 0 (got " + fmt_num(value) + ")");
}

void require_finite_positive(const char* where, const char* name, double value) {
  if (!std::isfinite(value) || value <= 0.0)
    throw ParameterError(where, name, "must be finite and > 0 (got " + fmt_num(value) + ")");
}

void require_at_least(const char* where, const char* name, long long value, long long lo) {
  if (value < lo)
    throw ParameterError(where, name, "must be >= " + std::to_string(lo) + " (got " + std::to_string(value) + ")");
}

void require_in(const char* where, const char* name, long long value, long long lo, long long hi) {
  if (value < lo || value > hi)
    throw ParameterError(
        where, name,
        "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + " (got " + std::to_string(value) + ")");
}

}  // namespace adfield
