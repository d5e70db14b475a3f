// bench/dqn: dqn-train's full update step (sample, action selection forward, target forward,
// loss, backward, Adam) for the thesis network; bench/dqn/compare.py runs it beside PyTorch.
// Prints: updates_per_second (median of 3 runs of N updates after a warm-up)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dqn/trainer.hpp"
#include "field/initial.hpp"
#include "field/series.hpp"

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 200;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 1;
  const bool keep = argc > 3 ? std::atoi(argv[3]) != 0 : true;
  if (keep) adfield::keep_freed_memory();
  adfield::DqnConfig cfg = adfield::DqnConfig::preset_named("thesis");
  cfg.threads = threads;
  // A tiny field: the environment is not exercised, only its grid is needed.
  adfield::FieldSeries f;
  f.grid = adfield::Grid{20, 20, 0.8};
  f.steps = 1;
  f.z.assign(2 * 20 * 20, 0.0);
  adfield::Trainer t(cfg, adfield::EnvParams{}, {&f}, adfield::ObsScale{});
  t.bench_updates(20);  // warm-up
  std::vector<double> rates;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    t.bench_updates(n);
    rates.push_back(n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(rates.begin(), rates.end());
  std::printf("%.3f\n", rates[1]);
  return 0;
}
