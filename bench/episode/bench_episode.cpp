// bench/episode: 30 lawnmower episodes on field-1 (300 steps, reconstruction included), one
// thread, in one command. Prints the wall time per episode and how it splits between the solver
// (reconstruction), the filter and identification, the mapping error, and I/O (reading the
// field file once, writing 30 episode files). Baseline: the target, 30 episodes < 1 s.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <unistd.h>

#include "episode/episode.hpp"
#include "episode/episode_file.hpp"
#include "io/field_file.hpp"

using namespace adfield;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench-episode FIELD-1.h5 [EPISODES]\n");
    return 2;
  }
  const int n = argc > 2 ? std::atoi(argv[2]) : 30;
  const auto t_read = Clock::now();
  const io::FieldFile field = io::read_field_file(argv[1]);
  const double read_s = std::chrono::duration<double>(Clock::now() - t_read).count();
  EpisodeParams p;
  p.save_every = 50;
  EpisodeMeta meta;
  meta.field_path = argv[1];
  meta.field_name = field.name;
  meta.field_id = io::field_id(field);
  meta.field_params = field.params;
  meta.grid = field.grid;
  meta.ts = field.ts;
  const auto starts = random_starts(field.grid, p.formation, n, 1);
  double solver = 0, filter = 0, error = 0, planner = 0, write = 0;
  std::vector<double> per_episode;
  const std::string dir = "/tmp/adfield-bench-episode-" + std::to_string(getpid());
  std::system(("mkdir -p " + dir).c_str());
  const auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    const auto te = Clock::now();
    LawnmowerPlanner lm;
    const EpisodeRecord r = run_episode(field, p, lm, starts[static_cast<size_t>(i)], derive_seed(1, i));
    const auto tw = Clock::now();
    write_episode_file(dir + "/ep-" + std::to_string(i) + ".h5", r, p, meta);
    write += std::chrono::duration<double>(Clock::now() - tw).count();
    per_episode.push_back(std::chrono::duration<double>(Clock::now() - te).count());
    solver += r.seconds_solver, filter += r.seconds_filter, error += r.seconds_error, planner += r.seconds_planner;
  }
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  std::system(("rm -rf " + dir).c_str());
  std::sort(per_episode.begin(), per_episode.end());
  std::printf("%d lawnmower episodes on %s, 300 steps each, one thread\n", n, field.name.c_str());
  std::printf("  total %.3f s (+ %.3f s reading the field file once); median %.2f ms per episode\n", total, read_s,
              1e3 * per_episode[per_episode.size() / 2]);
  std::printf("  split: solver %.1f %%, filter+identification %.1f %%, mapping error %.1f %%, planner %.1f %%, "
              "writing files %.1f %%\n",
              100 * solver / total, 100 * filter / total, 100 * error / total, 100 * planner / total, 100 * write / total);
  std::printf("  target 30 episodes < 1 s: %s (ratio target/actual %.2f)\n", total * 30.0 / n < 1.0 ? "met" : "missed",
              1.0 / (total * 30.0 / n));
  return 0;
}
