// adfield-gen: simulate the true advection-diffusion field from a config or an initial dataset.
#include <spdlog/spdlog.h>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "field/field_config.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {

Blob parse_blob(const std::string& text) {
  const std::vector<double> v = cli::parse_numbers("--blob", text, "ROW,COL,AMPLITUDE[,SIGMA_ROW,SIGMA_COL]");
  if (v.size() != 3 && v.size() != 5)
    throw UsageError("--blob: '" + text + "' must have 3 or 5 numbers: ROW,COL,AMPLITUDE[,SIGMA_ROW,SIGMA_COL]");
  Blob b;
  b.row = v[0];
  b.col = v[1];
  b.amplitude = v[2];
  if (v.size() == 5) {
    b.sigma_row = v[3];
    b.sigma_col = v[4];
  }
  return b;
}

// The config file's values with the options given on the command line over them.
struct GenOptions {
  std::string config_path;
  FieldConfig over;
  std::vector<std::string> blobs;
  std::string initial;
  double vx = 0, vy = 0;
  CLI::Option *name = nullptr, *rows = nullptr, *cols = nullptr, *dx = nullptr, *ts = nullptr, *steps = nullptr,
              *theta = nullptr, *o_vx = nullptr, *o_vy = nullptr;

  void add_config(CLI::App& app) {
    app.add_option("-c,--config", config_path,
                   "field config (TOML: name, [grid], [time], [physics], [[blob]], [initial])");
  }
  void add_overrides(CLI::App& app) {
    name = app.add_option("--name", over.name, "field name stored in the file")->group("general");
    rows = app.add_option("--rows", over.grid.rows, "[grid] rows (cells)")->group("grid");
    cols = app.add_option("--cols", over.grid.cols, "[grid] cols (cells)")->group("grid");
    dx = app.add_option("--dx", over.grid.dx, "[grid] cell size (length units)")->group("grid");
    ts = app.add_option("--ts", over.ts, "[time] time per step")->group("time");
    steps = app.add_option("--steps", over.steps, "[time] number of steps T_max")->group("time");
    theta = app.add_option("--theta", over.params.theta, "[physics] diffusion coefficient theta")->group("physics");
    o_vx = app.add_option("--vx", vx, "[physics] drift along rows (length/time)")->group("physics");
    o_vy = app.add_option("--vy", vy, "[physics] drift along columns (length/time)")->group("physics");
    app.add_option("--blob", blobs,
                   "[[blob]] ROW,COL,AMPLITUDE[,SIGMA_ROW,SIGMA_COL] in cells; repeat; replaces the config's blobs")
        ->group("initial condition");
    app.add_option("--initial", initial, "[initial] source: FILE:DATASET, a 2-D dataset resampled to the grid")
        ->group("initial condition");
  }

  FieldConfig resolve() const {
    FieldConfig cfg;
    if (!config_path.empty()) cfg = load_field_config(config_path);
    if (name->count()) cfg.name = over.name;
    if (rows->count()) cfg.grid.rows = over.grid.rows;
    if (cols->count()) cfg.grid.cols = over.grid.cols;
    if (dx->count()) cfg.grid.dx = over.grid.dx;
    if (ts->count()) cfg.ts = over.ts;
    if (steps->count()) cfg.steps = over.steps;
    if (theta->count()) cfg.params.theta = over.params.theta;
    if (o_vx->count()) cfg.params.v.x() = vx;
    if (o_vy->count()) cfg.params.v.y() = vy;
    if (!blobs.empty()) {
      cfg.blobs.clear();
      for (const auto& b : blobs) cfg.blobs.push_back(parse_blob(b));
      cfg.initial.clear();
    }
    if (!initial.empty()) cfg.initial = initial;
    cfg.validate(config_path.empty() ? "options" : config_path.c_str());
    return cfg;
  }
};

// The solver holds about six frames (state, stages, the initial condition); the file holds every
// frame (an upper bound: compression usually shrinks it).
void check_budget(const FieldConfig& cfg, const std::string& out_path, const cli::Limits& limits) {
  const double frame = 8.0 * cfg.grid.rows * static_cast<double>(cfg.grid.cols);
  const std::string grid = std::to_string(cfg.grid.rows) + "x" + std::to_string(cfg.grid.cols);
  io::check_memory(6.0 * frame, limits.max_memory_gib, "--rows, --cols: a " + grid + " grid");
  io::check_output_size(out_path, frame * (cfg.steps + 1.0), limits.max_output_gib,
                        std::to_string(cfg.steps + 1) + " frames of " + grid + " (--steps, --rows, --cols)");
}

// z at k = 0: the [initial] dataset resampled to the grid, or the blobs.
Frame initial_frame(const FieldConfig& cfg) {
  if (cfg.initial.empty()) return gaussian_blobs(cfg.grid, cfg.blobs);
  hsize_t r = 0, c = 0;
  const std::vector<double> v = io::read_2d_dataset(cfg.initial, r, c);
  const Frame src = Eigen::Map<const Frame>(v.data(), static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
  if (r != static_cast<hsize_t>(cfg.grid.rows) || c != static_cast<hsize_t>(cfg.grid.cols))
    spdlog::info("resampling {} from {}x{} to {}x{}", cfg.initial, r, c, cfg.grid.rows, cfg.grid.cols);
  return resample_bilinear(src, cfg.grid.rows, cfg.grid.cols);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Simulate the true field z(row, col, k), k = 0..steps, of dz/dt = theta lap z - v.grad z with z = 0 on the\n"
      "boundary, from a TOML config (configs/*.toml) and/or command-line options, and write it as an HDF5 field\n"
      "file (docs/hdf5.md). Options given on the command line override the config file."};
  cli::init_app(app, "adfield-gen");
  std::string out_path;
  bool quiet = false;
  GenOptions opts;
  opts.add_config(app);
  app.add_option("-o,--out", out_path, "output field file (.h5)")->required();
  app.add_flag("-q,--quiet", quiet, "no progress messages");
  cli::Limits limits;
  cli::add_limit_options(app, limits, "solver frames", "the field file");
  opts.add_overrides(app);

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("adfield-gen", quiet);
    io::install_interrupt_cleanup();
    const FieldConfig cfg = opts.resolve();
    check_budget(cfg, out_path, limits);
    const Frame z0 = initial_frame(cfg);
    spdlog::info("{}: {}x{} cells, dx={}, theta={}, v=[{}, {}], {} steps of ts={}", cfg.name, cfg.grid.rows,
                 cfg.grid.cols, cfg.grid.dx, cfg.params.theta, cfg.params.v.x(), cfg.params.v.y(), cfg.steps, cfg.ts);
    const int report_every = std::max(1, cfg.steps / 4);
    io::write_field_file(out_path, cfg, z0, "adfield-gen", [&](int k) {
      if (k > 0 && (k % report_every == 0 || k == cfg.steps)) spdlog::info("step {}/{}", k, cfg.steps);
    });
    spdlog::info("wrote {}", out_path);
    return 0;
  });
}
