#include "io/budget.hpp"

#include <sys/statvfs.h>

#include <cmath>
#include <cstdio>

#include "common/errors.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

namespace adfield::io {

namespace {
constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

std::string gib(double bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g GiB", bytes / kGiB);
  return buf;
}

void check_limit(double limit_gib, const char* option) {
  if (!(std::isfinite(limit_gib) && limit_gib > 0))
    throw ParameterError(std::string(option) + ": must be a finite number > 0 (got " + fmt_num(limit_gib) + ")");
}
}  // namespace

void check_memory(double bytes, double limit_gib, const std::string& what) {
  check_limit(limit_gib, "--max-memory-gib");
  if (bytes > limit_gib * kGiB)
    throw ParameterError(what + ": needs " + gib(bytes) + " of memory, above the limit of " + gib(limit_gib * kGiB) +
                         " (raise it with --max-memory-gib)");
}

void check_output_size(const std::string& path, double bytes, double limit_gib, const std::string& what) {
  check_limit(limit_gib, "--max-output-gib");
  check_output_path(path);  // an output that cannot be created at all says so first
  if (bytes > limit_gib * kGiB)
    throw ParameterError(path + ": " + what + " would write up to " + gib(bytes) + ", above the limit of " +
                         gib(limit_gib * kGiB) + " (raise it with --max-output-gib)");
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  struct statvfs fs {};
  if (statvfs(dir.c_str(), &fs) == 0) {
    const double free_bytes = static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
    if (bytes > free_bytes)
      throw OutputError(path + ": " + what + " would write up to " + gib(bytes) + ", more than the " + gib(free_bytes) +
                        " free there");
  }
}

FieldShape field_file_shape(const std::string& path) {
  InFile in(path, kFieldSchema, kFieldSchemaVersion);
  FieldShape s;
  s.rows = in.attr_int("rows");
  s.cols = in.attr_int("cols");
  s.steps = in.attr_int("steps");
  if (s.rows < 1 || s.cols < 1 || s.steps < 0) throw InputError(path + ": attributes rows, cols, steps out of range");
  return s;
}

}  // namespace adfield::io
