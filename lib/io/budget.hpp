#pragma once
// Up-front checks of what a run will need, so that an oversized request is refused with one line
// before any work instead of exhausting memory or filling the disk (docs/cli.md, "Limits").
#include <string>

namespace adfield::io {

/// Throws ParameterError "<what>: needs N GiB of memory, above the limit of L GiB (raise it with
/// --max-memory-gib)" when bytes exceed limit_gib (what names the file or options responsible),
/// and ParameterError for a limit that is not a finite positive number.
void check_memory(double bytes, double limit_gib, const std::string& what);
/// The same for the bytes a run will write to path (an upper bound: before compression),
/// "<path>: <what> would write up to ...", and OutputError when they exceed the free space of the
/// output's file system.
void check_output_size(const std::string& path, double bytes, double limit_gib, const std::string& what);

/// rows, cols and steps of a field file from its attributes, without reading the frames
/// (InputError as read_field_file for a missing or wrong file).
struct FieldShape {
  long long rows = 0, cols = 0, steps = 0;
  double frame_bytes() const { return 8.0 * static_cast<double>(rows) * static_cast<double>(cols); }
  double bytes() const { return frame_bytes() * static_cast<double>(steps + 1); }
};
FieldShape field_file_shape(const std::string& path);

}  // namespace adfield::io
