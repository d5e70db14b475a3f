#pragma once
// What bench/episode and bench/smoother share: n episodes on a field from the random starts of
// seed 1 (as episode-run --starts n --seed 1 draws them), one thread, each written to a
// temporary directory as episode-run would, timed.
#include <unistd.h>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "episode/episode.hpp"
#include "episode/episode_file.hpp"
#include "io/field_file.hpp"
#include "planning/planner.hpp"

namespace adfield::bench {

struct EpisodeTimes {
  double total = 0;                 ///< s, the whole loop
  double write = 0;                 ///< s, writing the files
  std::vector<double> per_episode;  ///< s, each episode with its file
};

/// Runs n episodes with p and a planner from make(seed); seen(record) after each.
inline EpisodeTimes time_episodes(const io::FieldFile& field, const EpisodeParams& p, int n,
                                  const std::function<std::unique_ptr<Planner>(std::uint64_t)>& make,
                                  const std::function<void(const EpisodeRecord&)>& seen) {
  const EpisodeMeta meta = episode_meta(field);
  const auto starts = random_starts(field.grid, p.formation, n, 1);
  const std::string dir = "/tmp/adfield-bench-" + std::to_string(getpid());
  std::system(("mkdir -p " + dir).c_str());
  EpisodeTimes t;
  const auto t0 = Clock::now();
  // In the calling thread, as episode-run --threads 1 runs them (its allocations from the main
  // heap, whose freed memory glibc treats as it does the tool's).
  for (int i = 0; i < n; ++i) {
    const auto te = Clock::now();
    const std::uint64_t seed = derive_seed(1, static_cast<std::uint64_t>(i));
    const std::unique_ptr<Planner> planner = make(seed);
    const EpisodeRecord r = run_episode(field, p, *planner, starts[static_cast<size_t>(i)], seed);
    const auto tw = Clock::now();
    write_episode_file(dir + "/ep-" + std::to_string(i) + ".h5", r, p, meta);
    t.write += since(tw);
    t.per_episode.push_back(since(te));
    seen(r);
  }
  t.total = since(t0);
  std::system(("rm -rf " + dir).c_str());
  return t;
}

}  // namespace adfield::bench
