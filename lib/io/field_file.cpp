#include "io/field_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "common/errors.hpp"
#include "field/solver.hpp"
#include "io/h5.hpp"

namespace adfield::io {

void write_field_file(const std::string& path, const FieldConfig& cfg, const Frame& z0, const std::string& tool,
                      const std::function<void(int)>& progress) {
  cfg.validate();
  Solver solver(cfg.grid, cfg.params, cfg.ts);
  if (z0.rows() != cfg.grid.rows || z0.cols() != cfg.grid.cols)
    throw ParameterError("write_field_file: initial condition does not match the grid");
  OutFile out(path, kFieldSchema, kFieldSchemaVersion, tool);
  H5::Group& root = out.root();
  set_attr(root, "name", cfg.name);
  set_attr(root, "config", to_toml(cfg));
  set_attr(root, "rows", cfg.grid.rows);
  set_attr(root, "cols", cfg.grid.cols);
  set_attr(root, "dx", cfg.grid.dx);
  set_attr(root, "ts", cfg.ts);
  set_attr(root, "steps", cfg.steps);
  set_attr(root, "theta", cfg.params.theta);
  set_attr(root, "v", std::vector<double>{cfg.params.v.x(), cfg.params.v.y()});
  set_attr(root, "substeps", solver.substeps());
  set_attr(root, "initial_source", cfg.initial.empty() ? std::string("blobs") : cfg.initial);
  if (!cfg.blobs.empty() && cfg.initial.empty()) {
    std::vector<double> b;
    for (const Blob& x : cfg.blobs) b.insert(b.end(), {x.row, x.col, x.amplitude, x.sigma_row, x.sigma_col});
    H5::DataSet ds =
        write_doubles(root, "blobs", b.data(), {cfg.blobs.size(), 5}, "cells,cells,concentration,cells,cells");
    set_attr(ds, "columns", "row,col,amplitude,sigma_row,sigma_col");
  }
  const hsize_t R = cfg.grid.rows, C = cfg.grid.cols;
  H5::DataSet z = create_frames(root, "z", static_cast<hsize_t>(cfg.steps) + 1, R, C, "concentration");
  set_attr(z, "axes", "k,row,col");
  set_attr(z, "ts", cfg.ts);
  Frame cur = z0;
  apply_dirichlet(cur);
  for (int k = 0; k <= cfg.steps; ++k) {
    if (k > 0) solver.step(cur);
    write_frame(z, static_cast<hsize_t>(k), cur.data(), R, C);
    if (progress) progress(k);
  }
  out.commit();
}

std::string field_id(const FieldFile& f) {
  std::uint64_t h = 1469598103934665603ULL;
  const std::string key = f.config_toml + "|" + std::to_string(f.grid.rows) + "x" + std::to_string(f.grid.cols) + "|" +
                          std::to_string(f.steps);
  for (unsigned char c : key) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

FieldFile read_field_file(const std::string& path) {
  InFile in(path, kFieldSchema, kFieldSchemaVersion);
  FieldFile f;
  f.path = path;
  f.name = in.has_attr("name") ? in.attr_string("name") : std::string("field");
  f.grid.rows = in.attr_int("rows", 0, std::numeric_limits<int>::max());
  f.grid.cols = in.attr_int("cols", 0, std::numeric_limits<int>::max());
  f.grid.dx = in.attr_double("dx");
  f.ts = in.attr_double("ts");
  f.steps = in.attr_int("steps", 0, std::numeric_limits<int>::max());
  f.params.theta = in.attr_double("theta");
  const auto v = in.attr_doubles("v");
  if (v.size() != 2) throw InputError(path + ": attribute 'v' must hold 2 values");
  f.params.v = Vec2(v[0], v[1]);
  if (in.has_attr("config")) f.config_toml = in.attr_string("config");
  try {
    f.grid.validate("field file");
    f.params.validate("field file");
    require_finite_positive("field file", "ts", f.ts);
  } catch (const ParameterError& e) {
    throw InputError(path + ": " + e.what());
  }
  std::vector<hsize_t> dims;
  f.z = in.read_doubles("z", dims, 3);
  if (dims[0] != static_cast<hsize_t>(f.steps) + 1 || dims[1] != static_cast<hsize_t>(f.grid.rows) ||
      dims[2] != static_cast<hsize_t>(f.grid.cols))
    throw InputError(path + ": dataset 'z' has shape [" + std::to_string(dims[0]) + "][" + std::to_string(dims[1]) +
                     "][" + std::to_string(dims[2]) + "], attributes say [" + std::to_string(f.steps + 1) + "][" +
                     std::to_string(f.grid.rows) + "][" + std::to_string(f.grid.cols) + "]");
  for (double x : f.z)
    if (!std::isfinite(x)) throw InputError(path + ": dataset 'z' holds NaN or Inf values");
  return f;
}

}  // namespace adfield::io
