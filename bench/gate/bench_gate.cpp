// bench/gate: the speed figures the regression gate (make regress) can hold on a shared machine,
// as ratios of an episode path against a fixed amount of plain numerical work measured beside it
// in the same process, interleaved, median over rounds. One thread.
//  * insert: N lawnmower episodes with --recon insert (spacetime estimator, the source's
//    reconstruction) against N x 300 steps of the field solver alone, the work the insert path
//    cannot avoid. The spacetime fit at every window (0.57 s -> 3.5 s for 30 episodes) moved it 6x.
//  * smoother: N lawnmower episodes with episode-run's defaults (smoother, marginal estimator)
//    against Cholesky factorisations (Eigen LLT) of a 1204 x 1204 SPD matrix, the size of one
//    smoother solve of a 300-step episode.
//  * writer: one smoother episode's file (maps every 10 steps, its uncertainty maps) written by
//    write_episode_file against its maps' values as float64 bytes written to a plain file
//    (std::ofstream, then renamed, as the tools' outputs are): a baseline fixed by the episode,
//    whatever the writer stores. The episode paths above write nothing, so only this one sees the
//    writer (deflate level 4 on every map took 1.7-1.9 s of 30 episodes; float32 without
//    compression 0.05 s of 10, docs/recon.md). Each is a few milliseconds, so the two are timed
//    in pairs, one file each, in alternating order and over the same two names (a rename replaces
//    the last one, so the files' pages do not pile up), and the ratio is the median of the 30 x
//    ROUNDS pairs' ratios: the medians of 30-file batches (0.05 s of plain writes) gave 1.3-6.1
//    for the same code on this machine, since a change of load within a batch is not in the other.
// Prints one line per path: `ratio NAME VALUE` after the figures; scripts/regress.sh compares
// VALUE with tests/regress/speed.csv.
#include <unistd.h>
#include <Eigen/Cholesky>

#include <sys/stat.h>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>

#include "../common/guard.hpp"
#include "../common/median.hpp"
#include "common/clock.hpp"
#include "common/heap.hpp"
#include "episode/episode.hpp"
#include "episode/episode_file.hpp"
#include "field/solver.hpp"
#include "io/field_file.hpp"
#include "planning/planner.hpp"

using namespace adfield;

namespace {

using bench::median;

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

// One episode file through the episode writer, to path (replacing the last one).
double write_one(const std::string& path, const EpisodeRecord& r, const EpisodeParams& p, const EpisodeMeta& meta) {
  const auto t0 = Clock::now();
  write_episode_file(path, r, p, meta);
  return since(t0);
}

long long file_size(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) std::abort();
  return static_cast<long long>(st.st_size);
}

// The bytes of the record's maps (saved frames and uncertainty) as float64.
long long map_bytes(const EpisodeRecord& r, const Grid& g) {
  return static_cast<long long>(r.saved_frames.size() + r.uncertainty.size()) * g.rows * g.cols * 8;
}

// buf as a plain file at path, written to a temporary name and renamed.
double raw_one(const std::string& path, const std::vector<char>& buf) {
  const auto t0 = Clock::now();
  {
    std::ofstream out(path + ".tmp", std::ios::binary);
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (!out) std::abort();
  }
  if (std::rename((path + ".tmp").c_str(), path.c_str()) != 0) std::abort();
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

  // The writer's episode: the smoother's, with episode-run's frames (every 10 steps) and its
  // uncertainty maps, run once.
  constexpr int kFiles = 30;
  EpisodeParams saved = smoother;
  saved.save_every = 10;
  LawnmowerPlanner planner;
  const EpisodeRecord rec =
      run_episode(field, saved, planner, random_starts(field.grid, saved.formation, 1, 1)[0], derive_seed(1, 0));
  const EpisodeMeta meta = episode_meta(field);
  const std::string dir = "/tmp/adfield-bench-gate-" + std::to_string(getpid());
  if (mkdir(dir.c_str(), 0755) != 0) std::abort();
  const std::vector<char> raw(static_cast<size_t>(map_bytes(rec, field.grid)), 'x');
  const std::string episode_path = dir + "/ep.h5", raw_path = dir + "/raw";

  std::vector<double> t_ins, t_solver, t_smo, t_chol;
  for (int r = 0; r < rounds; ++r) {
    t_solver.push_back(solver_steps(field, kInsert * 300));
    t_ins.push_back(episodes(field, insert, kInsert));
    t_chol.push_back(cholesky(1204, 10));
    t_smo.push_back(episodes(field, smoother, kSmoother));
  }
  std::vector<double> t_write, t_raw, pair_ratio;
  for (int i = 0; i < kFiles * rounds; ++i) {
    double w = 0, b = 0;
    if (i % 2 == 0) {
      w = write_one(episode_path, rec, saved, meta);
      b = raw_one(raw_path, raw);
    } else {
      b = raw_one(raw_path, raw);
      w = write_one(episode_path, rec, saved, meta);
    }
    t_write.push_back(w), t_raw.push_back(b), pair_ratio.push_back(w / b);
  }
  const long long bytes = file_size(episode_path);
  std::system(("rm -rf " + dir).c_str());
  report("insert", "30 lawnmower episodes (--recon insert)", t_ins, "9000 solver steps", t_solver);
  report("smoother", "2 lawnmower episodes (smoother, marginal)", t_smo, "10 Cholesky 1204^2", t_chol);
  std::printf(
      "writer: one episode file of %lld KiB %.2f ms; baseline its maps' %zu KiB of float64 as a plain file %.2f ms "
      "(medians of %zu pairs; the ratio is the median of the pairs' ratios)\n",
      bytes / 1024, 1e3 * median(t_write), raw.size() / 1024, 1e3 * median(t_raw), pair_ratio.size());
  std::printf("ratio writer %.3f\n", median(pair_ratio));
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-gate", [&] { return bench_main(argc, argv); });
}
