// bench/episode: 30 episodes on field-1 (300 steps, reconstruction and identification included),
// one thread, in one command: the lawnmower baseline, and with a weights file the full algorithm
// (--planner dqn: DQN, detector, identification windows, destinations, re-runs). Prints the wall
// time and how it splits between the solver (reconstruction and its re-runs), the filter and the
// RLS refreshes, the window estimators, the mapping error, the planner, and writing the files.
// Targets: 30 lawnmower episodes < 1 s; 30 dqn episodes < 2 s.
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "../common/episodes.hpp"
#include "../common/guard.hpp"
#include "../common/median.hpp"
#include "common/clock.hpp"
#include "common/heap.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"
#include "planning/full_planner.hpp"
#include "rl/dqn_planner.hpp"

using namespace adfield;

namespace {

void time_planner(const char* label, const io::FieldFile& field, int n, double target_s,
                  const std::function<std::unique_ptr<Planner>(std::uint64_t)>& make) {
  EpisodeParams p;
  p.save_every = 50;
  double solver = 0, filter = 0, identify = 0, error = 0, planner = 0;
  int reruns = 0;
  bench::EpisodeTimes t = bench::time_episodes(field, p, n, make, [&](const EpisodeRecord& r) {
    solver += r.seconds_solver, filter += r.seconds_filter, identify += r.seconds_identify;
    error += r.seconds_error, planner += r.seconds_planner;
    reruns += static_cast<int>(r.reruns.size());
  });
  const double total = t.total, write = t.write;
  std::vector<double>& per_episode = t.per_episode;
  std::sort(per_episode.begin(), per_episode.end());
  std::printf("%d %s episodes on %s, 300 steps each, one thread (%d reconstruction re-runs in all)\n", n, label,
              field.name.c_str(), reruns);
  std::printf("  total %.3f s; median %.2f ms per episode\n", total, 1e3 * per_episode[per_episode.size() / 2]);
  std::printf(
      "  split: solver %.1f %%, filter+RLS %.1f %%, window estimators %.1f %%, mapping error %.1f %%, "
      "planner %.1f %%, writing files %.1f %%\n",
      100 * solver / total, 100 * filter / total, 100 * identify / total, 100 * error / total, 100 * planner / total,
      100 * write / total);
  const double scaled = total * 30.0 / n;
  std::printf("  target 30 episodes < %.0f s: %s (ratio target/actual %.2f)\n", target_s,
              scaled < target_s ? "met" : "missed", target_s / scaled);
}
// The field's frames written as a field file stores them (float64, contiguous, plain) and as field
// files did before 2026-12-25 (shuffle + deflate 1, a frame per chunk), then read whole by
// InFile, as read_field_file reads z; interleaved, 5 rounds, medians.
void time_field_storage(const io::FieldFile& field) {
  const std::string dir = "/tmp/adfield-bench-episode-" + std::to_string(getpid());
  const hsize_t K = static_cast<hsize_t>(field.steps) + 1, R = static_cast<hsize_t>(field.grid.rows),
                C = static_cast<hsize_t>(field.grid.cols);
  const std::string plain = dir + "-plain.h5", deflated = dir + "-deflated.h5";
  for (const auto& [path, storage] :
       {std::pair{plain, io::FrameStorage::f64_plain}, std::pair{deflated, io::FrameStorage::f64_deflate}}) {
    io::OutFile out(path, "adfield.bench", 1, "bench-episode");
    H5::DataSet z = io::create_frames(out.root(), "z", K, R, C, "concentration", storage);
    for (hsize_t k = 0; k < K; ++k) io::write_frame(z, k, field.frame(static_cast<int>(k)).data(), R, C);
    out.commit();
  }
  std::vector<double> t_plain, t_deflated;
  double sink = 0;
  for (int r = 0; r < 5; ++r)
    for (const std::string& path : {plain, deflated}) {
      const auto t0 = Clock::now();
      std::vector<hsize_t> dims;
      const std::vector<double> z = io::InFile(path, "adfield.bench", 1).read_doubles("z", dims, 3);
      (path == plain ? t_plain : t_deflated).push_back(since(t0));
      sink += z.back();
    }
  std::remove(plain.c_str());
  std::remove(deflated.c_str());
  if (!std::isfinite(sink)) std::abort();
  const double plain_s = bench::median(t_plain), deflated_s = bench::median(t_deflated);
  std::printf(
      "the field's %llu frames read whole: plain (as stored) %.3f s, shuffle + deflate 1 (before) %.3f s (ratio %.1f; "
      "medians of 5 interleaved rounds)\n",
      static_cast<unsigned long long>(K), plain_s, deflated_s, deflated_s / plain_s);
}

int bench_main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench-episode FIELD-1.h5 [WEIGHTS.h5] [EPISODES]\n");
    return 2;
  }
  const int n = argc > 3 ? std::atoi(argv[3]) : 30;
  const auto t_read = Clock::now();
  retain_freed_memory();  // as the tools do (common/heap.hpp)
  const io::FieldFile field = io::read_field_file(argv[1]);
  std::printf("reading the field file once: %.3f s\n", since(t_read));
  time_field_storage(field);
  time_planner("lawnmower", field, n, 1.0, [](std::uint64_t) { return std::make_unique<LawnmowerPlanner>(); });
  if (argc > 2) {
    const Mlp net = read_weights_file(argv[2]);
    time_planner("dqn (full algorithm)", field, n, 2.0, [&](std::uint64_t seed) {
      return std::make_unique<FullPlanner>(std::make_unique<DqnOnlyPlanner>(net), FullPlannerParams{}, seed, "dqn");
    });
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-episode", [&] { return bench_main(argc, argv); });
}
