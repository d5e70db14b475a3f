// bench/dqn: dqn-train's full update step (sample, action-selection forward, target forward,
// loss, backward, Adam) for the thesis network; bench/dqn/compare.py runs it beside PyTorch.
// usage: bench-dqn [UPDATES [THREADS [GEMM]]]   (GEMM: onednn | aten)
// Prints: updates per second (median of 3 runs of UPDATES updates after a warm-up) and the kernel
// set OpenBLAS runs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "../common/guard.hpp"
#include "common/heap.hpp"
#include "dqn/trainer.hpp"
#include "field/series.hpp"

namespace {
int bench_main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 200;
  adfield::retain_freed_memory();  // as the tools do (common/heap.hpp)
  adfield::DqnConfig cfg = adfield::DqnConfig::preset_named("thesis");
  if (argc > 2) cfg.threads = std::atoi(argv[2]);
  if (argc > 3) cfg.gemm = argv[3];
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
  std::printf("%.3f %s\n", rates[1], adfield::blas_core().c_str());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-dqn", [&] { return bench_main(argc, argv); });
}
