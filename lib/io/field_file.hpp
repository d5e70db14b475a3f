#pragma once
// Field files (schema "adfield.field"): the true field z[k][row][col], k = 0..steps.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "field/field_config.hpp"
#include "field/series.hpp"
#include "field/types.hpp"

namespace adfield::io {

inline constexpr const char* kFieldSchema = "adfield.field";
inline constexpr int kFieldSchemaVersion = 1;

/// A field series read from a file, with where it came from.
struct FieldFile : FieldSeries {
  std::string path;
  std::string config_toml;
};

/// Simulates cfg from z0 and writes every frame to `path` atomically. progress(k) is called
/// after frame k is written (may be empty).
void write_field_file(const std::string& path, const FieldConfig& cfg, const Frame& z0, const std::string& tool,
                      const std::function<void(int)>& progress = {});

/// A short stable identifier of the true field: FNV-1a of its config text and grid, in hex.
std::string field_id(const FieldFile& f);

/// Reads and checks a field file; InputError names the file and what is wrong.
FieldFile read_field_file(const std::string& path);

}  // namespace adfield::io
