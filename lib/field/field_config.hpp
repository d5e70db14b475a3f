#pragma once
// The configuration of one simulated field (configs/*.toml, adfield-gen's options).
#include <string>
#include <vector>

#include "field/initial.hpp"
#include "field/types.hpp"

namespace adfield {

struct FieldConfig {
  std::string name = "field";
  Grid grid;                ///< [grid] rows, cols, dx
  double ts = 0.1;          ///< [time] ts: time units per decision step
  int steps = 300;          ///< [time] steps: T_max, frames 0..steps are simulated
  FieldParams params;       ///< [physics] theta, v = [vx, vy]
  std::vector<Blob> blobs;  ///< [[blob]] row, col, amplitude, sigma_row, sigma_col (cells)
  std::string initial;      ///< [initial] source = "FILE:DATASET"; replaces the blobs when set

  /// Throws ParameterError naming the first invalid value.
  /// Throws ParameterError "<where>: ..."; where names the config file or "options".
  void validate(const std::string& where = "options") const;
};

/// Parses a TOML file; unknown keys, wrong types and syntax errors throw InputError naming the
/// file, the line and the key.
FieldConfig load_field_config(const std::string& path);

/// The same configuration as TOML text (stored in every field file).
std::string to_toml(const FieldConfig& cfg);

}  // namespace adfield
