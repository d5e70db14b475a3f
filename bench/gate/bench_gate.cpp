// bench/gate: the speed figures the regression gate (make regress) can hold on a shared machine,
// as ratios of an episode path against a fixed amount of plain numerical work measured beside it
// in the same process, interleaved, median over rounds. One thread.
//  * insert: N lawnmower episodes with --recon insert (spacetime estimator, the source's
//    reconstruction) against N x 300 steps of the field solver alone, the work the insert path
//    cannot avoid. The spacetime fit at every window (0.57 s -> 3.5 s for 30 episodes) moved it 6x.
//  * smoother: N lawnmower episodes with episode-run's defaults (smoother, marginal estimator)
//    against Cholesky factorisations (Eigen LLT) of a 1204 x 1204 SPD matrix, the size of one
//    smoother solve of a 300-step episode.
// Prints one line per path: `ratio NAME VALUE` after the figures; scripts/regress.sh compares
// VALUE with tests/regress/speed.csv.
#include <Eigen/Cholesky>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "../common/guard.hpp"
#include "common/clock.hpp"
#include "common/heap.hpp"
#include "episode/episode.hpp"
#include "field/solver.hpp"
#include "io/field_file.hpp"
#include "planning/planner.hpp"

using namespace adfield;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double episodes(const io::FieldFile& field, const EpisodeParams& p, int n) {
  const auto starts = random_starts(field.grid, p.formation, n, 1);
  const auto t0 = Clock::now();
  double sink = 0;
  for (int i = 0; i < n; ++i) {
    LawnmowerPlanner pl;
    const EpisodeRecord r = run_episode(field, p, pl, starts[static_cast<size_t>(i)], derive_seed(1, i));
    sink += r.e_map.back();
  }
  if (!(sink >= 0)) std::abort();  // keep the work observable
  return since(t0);
}

double solver_steps(const io::FieldFile& field, int steps) {
  Solver solver(field.grid, field.params, field.ts);
  Frame z = field.frame(0);
  const auto t0 = Clock::now();
  for (int k = 0; k < steps; ++k) solver.step(z);
  if (!(z.abs().sum() >= 0)) std::abort();
  return since(t0);
}

double cholesky(int m, int reps) {
  Eigen::MatrixXd b = Eigen::MatrixXd::Random(m, m);
  const Eigen::MatrixXd a = b * b.transpose() + m * Eigen::MatrixXd::Identity(m, m);
  const auto t0 = Clock::now();
  double sink = 0;
  for (int r = 0; r < reps; ++r) sink += Eigen::LLT<Eigen::MatrixXd>(a).matrixL()(m - 1, m - 1);
  if (!(sink > 0)) std::abort();
  return since(t0);
}

void report(const char* name, const char* what, const std::vector<double>& work, const char* base,
            const std::vector<double>& baseline) {
  const double w = median(work), b = median(baseline);
  std::printf("%s: %s %.3f s; baseline %s %.3f s (medians of %zu interleaved rounds)\n", name, what, w, base, b,
              work.size());
  std::printf("ratio %s %.3f\n", name, w / b);
}

int bench_main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench-gate FIELD-1.h5 [ROUNDS]\n");
    return 2;
  }
  const int rounds = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const io::FieldFile field = io::read_field_file(argv[1]);
  retain_freed_memory();  // as the tools do (common/heap.hpp)
  constexpr int kInsert = 30, kSmoother = 2;

  EpisodeParams insert;  // the library's defaults are episode-run's --recon insert
  insert.save_every = 0;
  EpisodeParams smoother;
  smoother.save_every = 0;
  smoother.recon = ReconMethod::smoother;
  smoother.v_estimator = smoother.theta_estimator = Method::marginal;
  smoother.rerun = default_rerun(ReconMethod::smoother);

  std::vector<double> t_ins, t_solver, t_smo, t_chol;
  for (int r = 0; r < rounds; ++r) {
    t_solver.push_back(solver_steps(field, kInsert * 300));
    t_ins.push_back(episodes(field, insert, kInsert));
    t_chol.push_back(cholesky(1204, 10));
    t_smo.push_back(episodes(field, smoother, kSmoother));
  }
  report("insert", "30 lawnmower episodes (--recon insert)", t_ins, "9000 solver steps", t_solver);
  report("smoother", "2 lawnmower episodes (smoother, marginal)", t_smo, "10 Cholesky 1204^2", t_chol);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-gate", [&] { return bench_main(argc, argv); });
}
