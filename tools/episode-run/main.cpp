// episode-run: run a planner over a field from one or many starts; write one episode file each.
#include <spdlog/spdlog.h>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/episode.hpp"
#include "episode/episode_file.hpp"
#include "episode_cli/episode_options.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

int main(int argc, char** argv) {
  CLI::App app{
      "Run the formation over a true field with a planner from one start (--start) or many random starts\n"
      "(--starts N --seed S): measure, filter, identify theta and v, reconstruct, and write one episode file per\n"
      "start (docs/hdf5.md). With --starts N, OUT.h5 becomes OUT-000.h5 ... OUT-<N-1>.h5."};
  cli::init_app(app, "episode-run");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::string field_path, out_path;
  EpisodeOptions o;
  EpisodeParams& p = o.p;
  app.add_option("-f,--field", field_path, "true field file (adfield-gen output)")->required();
  app.add_option("-o,--out", out_path, "output episode file (.h5)")->required();
  add_episode_options(app, o);
  cli::Limits limits;
  cli::add_limit_options(app, limits, "field and reconstruction frames", "the episode files");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("episode-run", o.quiet);
    io::install_interrupt_cleanup();
    resolve_episode_options(o);

    check_episode_budget(o, field_path, out_path, limits);
    const io::FieldFile field = io::read_field_file(field_path);
    const std::vector<Cell> cells = episode_starts(o, field, field_path);
    // Fail on an unwritable destination before running anything.
    const int n = static_cast<int>(cells.size());
    io::check_output_path(numbered_path(out_path, 0, n));
    const std::vector<int> idx = episode_indices(o, n);  // a bad --only before any work

    EpisodeMeta meta = episode_meta(field);
    meta.field_path = field_path;
    meta.field_id = io::field_id(field);
    meta.options = recorded_command(argc, argv);

    run_episodes(static_cast<int>(idx.size()), o.threads, [&](int j) {
      const int i = idx[static_cast<size_t>(j)];
      const std::uint64_t s = derive_seed(o.seed, static_cast<std::uint64_t>(i));
      std::unique_ptr<Planner> pl = make_episode_planner(o, s);
      const EpisodeRecord rec = run_episode(field, p, *pl, cells[static_cast<size_t>(i)], s);
      write_episode_file(numbered_path(out_path, i, n), rec, p, meta);
    });
    if (n == 1)
      spdlog::info("wrote {}", out_path);
    else
      spdlog::info("wrote {} ... {}", numbered_path(out_path, idx.front(), n), numbered_path(out_path, idx.back(), n));
    return 0;
  });
}
