// Times lib/field's solver on one problem size; bench/field/compare.py runs it beside numpy.
// Prints one line: rows cols steps substeps median_seconds checksum
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "../common/guard.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"

namespace {
int bench_main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: bench-field ROWS COLS STEPS REPEATS\n");
    return 2;
  }
  const int rows = std::atoi(argv[1]), cols = std::atoi(argv[2]), steps = std::atoi(argv[3]),
            repeats = std::atoi(argv[4]);
  const adfield::Grid g{rows, cols, 0.8};
  const adfield::FieldParams p{1.0, adfield::Vec2(0.6, -0.8)};
  const adfield::Frame z0 = adfield::gaussian_blobs(g, {{0.3 * rows, 0.4 * cols, 20.9, 0.1 * rows, 0.14 * cols},
                                                        {0.7 * rows, 0.7 * cols, 20.9, 0.1 * rows, 0.14 * cols}});
  adfield::Solver solver(g, p, 0.1);
  std::vector<double> times;
  adfield::Frame z;
  for (int r = 0; r < repeats; ++r) {
    z = z0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < steps; ++k) solver.step(z);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(times.begin(), times.end());
  std::printf("%d %d %d %d %.9f %.17g\n", rows, cols, steps, solver.substeps(), times[times.size() / 2], z.sum());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-field", [&] { return bench_main(argc, argv); });
}
