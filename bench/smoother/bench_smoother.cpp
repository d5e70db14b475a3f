// bench/smoother: the PDE-constrained smoother (lib/recon/smoother.hpp), one thread.
//  0. The units the marginal estimator and the parameter uncertainty repeat (units.cpp): a
//     propagator for a new theta, v (the dense Pade expm, the baseline, beside the tridiagonal
//     one), an axis's factor vectors (the binary powers, the baseline, beside the closed form), an
//     axis's Gram matrix (gram, the baseline, beside factor_gram under the kernel's factor) and
//     one fit-subset log likelihood.
//  1. One solve from scratch (factor vectors, products, the m x m Cholesky, the mean) for a
//     300-step lawnmower track on field-1's grid (m = 1204), median of 7; the same Cholesky by
//     Eigen's LLT beside it; one uncertainty map; one prior fit.
//  2. Scaling: the same at 150 and 600 steps (m), and on a 200 x 200 grid (the grid), with the
//     memory of the factor.
//  3. 30 episodes on field-1 with episode-run's defaults for each reconstruction (smoother: the
//     marginal estimator, and for dqn the uncertainty rule; insert: spacetime, toward), and the
//     smoother with the spacetime estimator (its own cost without the marginal estimator's),
//     lawnmower and, with a weights file, the full algorithm: total, split, and the ratios; the
//     marginal rows also with the simplex alone as the marginal estimate's search (--marginal-search
//     simplex, the method before), beside the default's Newton steps, and with the prior fitted
//     again only when the measurements have doubled (--prior-refit-data-growth 2, before), and with
//     the polish's Newton step on its own full stencil (--polish-full-stencil, before) beside the
//     default's scaled fit-subset Hessian, and with the Newton search stepping on past a saddle
//     and at theta's bound (the default) beside the simplex there (--no-newton-saddle-free, before),
//     and with the reported sd under the plume's amplitude (the default) beside the stationary
//     one (--sd-plume-gain 0, before), and with the axis powers in closed form (the default)
//     beside the binary powers everywhere (SmootherParams::closed_form_powers false, before).
//     Sections 0-2 run with glibc's heap defaults. Section 3 keeps freed memory, as the tools do
//     (common/heap.hpp), and its baseline is the smoother rows again in a fresh process with the
//     defaults (--heap-defaults), run first. Episodes run in the calling thread, as the tool's.
//  4. (--scaling only) One episode against steps and grid size.
// Targets (issue 18): 30 field-1 episodes with the defaults, dqn <= 6 s, lawnmower <= 8 s.
#include <unistd.h>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Cholesky>

#include "../common/episodes.hpp"
#include "../common/guard.hpp"
#include "../common/median.hpp"
#include "common/clock.hpp"
#include "common/errors.hpp"
#include "common/heap.hpp"
#include "field/initial.hpp"
#include "field/solver.hpp"
#include "io/field_file.hpp"
#include "planning/full_planner.hpp"
#include "recon/smoother.hpp"
#include "rl/dqn_planner.hpp"
#include "track.hpp"
#include "units.hpp"

using namespace adfield;
using adfield::bench::feed;
using adfield::bench::median;

namespace {
struct SolveTimes {
  double solve, eigen_llt, variance, fit, factor_mib;
  int m;
};

SolveTimes time_solve(const Grid& g, int steps, bool with_eigen) {
  const FieldParams truth{1.0, Vec2(0.6, -0.8)};
  const double ts = 0.1;
  const Frame z0 = gaussian_blobs(g, {{g.rows * 0.17, g.cols * 0.41, 20.9, g.rows * 0.1, g.cols * 0.14},
                                      {g.rows * 0.72, g.cols * 0.69, 20.9, g.rows * 0.1, g.cols * 0.14}});
  SmootherParams sp;
  sp.fit = false;
  Smoother sm(g, ts, 0.1, sp);
  sm.set_field_params(truth);
  feed(sm, g, steps, z0, truth, ts);
  SolveTimes out{};
  out.m = sm.measurements();
  std::vector<double> t;
  for (int rep = 0; rep < 7; ++rep) {
    // Alternating theta forces a rebuild from scratch at every repetition.
    sm.set_field_params(FieldParams{rep % 2 ? 1.0 : 1.01, truth.v});
    const auto t0 = Clock::now();
    const Frame mu = sm.mean(steps);
    t.push_back(since(t0));
    if (!std::isfinite(mu.sum())) std::abort();
  }
  out.solve = median(t);
  out.factor_mib = double(out.m) * out.m * 8.0 / (1024.0 * 1024.0);
  if (with_eigen) {
    // The same covariance matrix factored by Eigen (no BLAS), as a second method and a timing.
    Eigen::MatrixXd S(out.m, out.m);
    Eigen::MatrixXd basis = Eigen::MatrixXd::Random(out.m, out.m);
    S = basis * basis.transpose() / out.m + Eigen::MatrixXd::Identity(out.m, out.m);
    std::vector<double> te;
    for (int rep = 0; rep < 3; ++rep) {
      const auto t0 = Clock::now();
      Eigen::LLT<Eigen::MatrixXd> llt(S);
      te.push_back(since(t0));
      if (llt.info() != Eigen::Success) std::abort();
    }
    out.eigen_llt = median(te);
  }
  std::vector<double> tv;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = Clock::now();
    const Frame v = sm.variance(steps);
    tv.push_back(since(t0));
    if (!std::isfinite(v.sum())) std::abort();
  }
  out.variance = median(tv);
  SmootherParams fp;
  Smoother fit(g, ts, 0.1, fp);
  fit.set_field_params(truth);
  feed(fit, g, steps, z0, truth, ts);
  const auto t0 = Clock::now();
  fit.fit_prior();
  out.fit = since(t0);
  return out;
}

// Before the default of 1.5 (docs/recon.md) the prior was fitted again when the measurements doubled.
constexpr double kRefitBefore = 2.0;

// A method before, beside the default: its row's label and what it changes.
struct Before {
  const char* label;
  std::function<void(EpisodeParams&)> apply;
};
const Before kSimplex{"simplex", [](EpisodeParams& p) { p.marginal_search = MarginalSearch::simplex; }};
const Before kRefitDoubling{"prior refit x2", [](EpisodeParams& p) { p.prior_refit_data_growth = kRefitBefore; }};
const Before kSimplexAtSaddle{"simplex at saddles", [](EpisodeParams& p) { p.smoother.newton_saddle_free = false; }};
const Before kPolishStencil{"polish stencil", [](EpisodeParams& p) { p.smoother.polish_scaled_hessian = false; }};
const Before kStationarySd{"stationary sd", [](EpisodeParams& p) { p.smoother.sd_plume_gain = 0.0; }};
const Before kBinaryPowers{"binary powers", [](EpisodeParams& p) { p.smoother.closed_form_powers = false; }};

void episodes(const io::FieldFile& field, int n, ReconMethod method, const Mlp* net, bool marginal, double& total_out,
              const Before* before = nullptr) {
  EpisodeParams p;
  p.recon = method;
  if (before) before->apply(p);
  const bool smoother = method == ReconMethod::smoother;
  p.rerun = default_rerun(method);
  p.v_estimator = p.theta_estimator = marginal ? Method::marginal : Method::spacetime;
  if (!marginal) p.marginal_every = 0;  // no marginal rows either
  FullPlannerParams fp;
  fp.destination.rule = smoother ? DestinationRule::uncertainty : DestinationRule::toward;
  fp.destination.distance_cells = default_destination_distance(fp.destination.rule);
  double recon = 0, fac = 0, mean = 0, var = 0, fit = 0, marg = 0, identify = 0;
  std::vector<double> final_err;
  const auto make = [&](std::uint64_t seed) -> std::unique_ptr<Planner> {
    if (net) return std::make_unique<FullPlanner>(std::make_unique<DqnOnlyPlanner>(*net), fp, seed, "dqn");
    return std::make_unique<LawnmowerPlanner>();
  };
  const bench::EpisodeTimes t = bench::time_episodes(field, p, n, make, [&](const EpisodeRecord& r) {
    recon += r.seconds_solver, identify += r.seconds_identify + r.seconds_filter;
    fac += r.seconds_smoother_factor, mean += r.seconds_smoother_mean, var += r.seconds_smoother_variance;
    fit += r.seconds_smoother_fit, marg += r.seconds_smoother_marginal;
    final_err.push_back(r.e_map.back() / r.field_mass.back());
  });
  const double total = t.total, write = t.write;
  double me = 0;
  for (double e : final_err) me += e / n;
  const std::string estimator =
      std::string(marginal ? "marginal" : "spacetime") + (before ? ", " : "") + (before ? before->label : "");
  std::printf("  %-8s %-9s total %6.2f s; reconstruction %5.2f s", recon_method_name(method), estimator.c_str(), total,
              recon);
  if (method == ReconMethod::smoother)
    std::printf(" (factor %.2f, mean %.2f, uncertainty %.2f, prior fit %.2f)", fac, mean, var, fit);
  std::printf("; identification %.2f s", identify);
  if (marginal) std::printf(" (marginal estimator %.2f)", marg);
  std::printf("; writing %.2f s; mean final e_M/sum|z| %.3f\n", write, me);
  total_out = total;
}
// Runs this bench with --heap-defaults in a fresh process (so that nothing before has moved
// glibc's adaptive thresholds), echoes its rows and returns each planner's total.
std::vector<double> heap_baseline(const char* self, const char* field, int n, const std::string& weights,
                                  size_t planners) {
  std::printf(
      "3. the baseline: %d smoother (marginal) episodes per planner in a fresh process with glibc's heap "
      "defaults\n",
      n);
  std::fflush(stdout);
  const std::string cmd = std::string("'") + self + "' --heap-defaults '" + field + "' " + std::to_string(n) +
                          (weights.empty() ? "" : " '" + weights + "'");
  std::vector<double> out;
  FILE* child = popen(cmd.c_str(), "r");
  if (!child) return out;
  char line[4096];
  while (std::fgets(line, sizeof line, child)) {
    double t = 0;
    if (std::sscanf(line, "heap-defaults %lf", &t) == 1)
      out.push_back(t);
    else
      std::fputs(line, stdout);
  }
  if (pclose(child) != 0 || out.size() != planners) std::fprintf(stderr, "bench-smoother: the heap baseline failed\n");
  return out;
}
}  // namespace

// 4. (--scaling) One lawnmower episode with episode-run's smoother defaults (the marginal
// estimator) on field-1's plume scaled to the grid (the blobs at the same relative places and
// widths, dx = 0.8, the same theta, v), against steps (300, 600, 1200 on 100 x 100) and grid
// (100, 200, 400 cells a side, 300 steps): the wall time and its split.
void scaling() {
  std::printf(
      "4. scaling of one lawnmower episode (smoother defaults, marginal estimator), one thread; then the same "
      "episode with the simplex alone (--marginal-search simplex, the method before), and on 100^2 with insert's "
      "re-run thresholds (0.05, 5 %%: the smoother's before 2026-12-24)\n");
  std::printf("  %-9s %5s %5s %8s %9s %8s %8s %8s %8s %8s %8s %18s %22s\n", "grid", "steps", "m", "factor", "total",
              "factor", "mean", "uncert", "priorfit", "marginal", "other", "simplex: total, marginal",
              "thresholds: total, factor");
  for (const auto& [side, steps] :
       std::vector<std::pair<int, int>>{{100, 300}, {100, 600}, {100, 1200}, {200, 300}, {400, 300}}) {
    FieldSeries f;
    f.name = "scaled";
    f.grid = Grid{side, side, 0.8};
    f.params = FieldParams{1.0, Vec2(0.6, -0.8)};
    f.ts = 0.1;
    f.steps = steps;
    const double s = side / 100.0;
    Frame z = gaussian_blobs(f.grid, {{17 * s, 41 * s, 20.9, 10 * s, 14 * s}, {72 * s, 69 * s, 20.9, 10 * s, 14 * s}});
    apply_dirichlet(z);  // as adfield-gen does before the first frame
    Solver solver(f.grid, f.params, f.ts);
    f.z.reserve(static_cast<size_t>(steps + 1) * static_cast<size_t>(z.size()));
    for (int k = 0; k <= steps; ++k) {
      if (k > 0) solver.step(z);
      f.z.insert(f.z.end(), z.data(), z.data() + z.size());
    }
    EpisodeParams p;  // episode-run's smoother defaults
    p.recon = ReconMethod::smoother;
    p.v_estimator = p.theta_estimator = Method::marginal;
    const Cell start{side / 2, side / 2};
    auto run = [&](MarginalSearch search, double& seconds,
                   RerunThresholds rerun = default_rerun(ReconMethod::smoother)) {
      p.marginal_search = search;
      p.rerun = rerun;
      LawnmowerPlanner planner;
      const auto t0 = Clock::now();
      EpisodeRecord r = run_episode(f, p, planner, start, derive_seed(1, 0));
      seconds = since(t0);
      return r;
    };
    double total = 0, simplex_total = 0;
    const EpisodeRecord r = run(MarginalSearch::newton, total);
    const double simplex_marg = run(MarginalSearch::simplex, simplex_total).seconds_smoother_marginal;
    double thresholds_total = NAN, thresholds_factor = NAN;
    if (side == 100)
      thresholds_factor =
          run(MarginalSearch::newton, thresholds_total, default_rerun(ReconMethod::insert)).seconds_smoother_factor;
    const int m = 4 * static_cast<int>(r.e_map.size());
    const double fac = r.seconds_smoother_factor, mean = r.seconds_smoother_mean, var = r.seconds_smoother_variance,
                 fit = r.seconds_smoother_fit, marg = r.seconds_smoother_marginal;
    std::printf("  %4d^2    %5d %5d %6.0fMiB %8.2fs %7.2fs %7.2fs %7.2fs %7.2fs %7.2fs %7.2fs %8.2fs, %7.2fs", side,
                steps, m, 8.0 * m * m / (1024.0 * 1024.0), total, fac, mean, var, fit, marg,
                total - fac - mean - var - fit - marg, simplex_total, simplex_marg);
    if (std::isnan(thresholds_total))
      std::printf("   (not run)\n");
    else
      std::printf(" %12.2fs, %7.2fs (x%.2f)\n", thresholds_total, thresholds_factor, total / thresholds_total);
  }
}

// --heap-defaults FIELD N [WEIGHTS]: only the smoother-marginal rows of section 3, with glibc's
// heap defaults; one line "heap-defaults SECONDS" per planner after its row.
int heap_defaults(int argc, char** argv) {
  const io::FieldFile field = io::read_field_file(argv[2]);
  const int n = std::atoi(argv[3]);
  std::optional<Mlp> net;
  if (argc > 4) net = read_weights_file(argv[4]);
  std::vector<const Mlp*> planners{nullptr};
  if (net) planners.push_back(&*net);
  for (const Mlp* planner : planners) {
    std::printf("  (%s, heap defaults)", planner ? "dqn" : "lawnmower");
    double t = 0;
    episodes(field, n, ReconMethod::smoother, planner, true, t);
    std::printf("heap-defaults %.6f\n", t);
  }
  return 0;
}

namespace {
int bench_main(int argc, char** argv) {
  if (argc > 3 && std::string(argv[1]) == "--heap-defaults") return heap_defaults(argc, argv);
  if (argc > 1 && std::string(argv[1]) == "--scaling") {
    scaling();
    return 0;
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench-smoother FIELD-1.h5 [EPISODES [WEIGHTS.h5]]  |  bench-smoother --scaling\n");
    return 2;
  }
  const int n = argc > 2 ? std::atoi(argv[2]) : 30;
  // Read first: a wrong path fails now, not after sections 0-2.
  const io::FieldFile field = io::read_field_file(argv[1]);
  std::optional<Mlp> net;
  if (argc > 3) net = read_weights_file(argv[3]);
  bench::time_units();
  std::printf("1. one solve from scratch, 300 steps on 100 x 100 (median of 7)\n");
  const SolveTimes a = time_solve(Grid{100, 100, 0.8}, 300, true);
  std::printf("  m = %d: solve %.3f s (target <= 0.1 s: %s); the Cholesky alone by Eigen's LLT %.3f s\n", a.m, a.solve,
              a.solve <= 0.1 ? "met" : "missed", a.eigen_llt);
  std::printf("  uncertainty map %.3f s; prior fit %.3f s; factor %.1f MiB\n", a.variance, a.fit, a.factor_mib);
  std::printf("2. scaling (solve, uncertainty map, prior fit, factor memory)\n");
  for (const auto& [g, steps] : std::vector<std::pair<Grid, int>>{
           {Grid{100, 100, 0.8}, 150}, {Grid{100, 100, 0.8}, 600}, {Grid{200, 200, 0.8}, 300}}) {
    const SolveTimes s = time_solve(g, steps, false);
    std::printf("  %d x %d, %d steps, m = %d: solve %.3f s, uncertainty %.3f s, fit %.3f s, factor %.1f MiB\n", g.rows,
                g.cols, steps, s.m, s.solve, s.variance, s.fit, s.factor_mib);
  }
  std::vector<const Mlp*> planners{nullptr};
  if (net) planners.push_back(&*net);
  // The baseline for the heap (common/heap.hpp): the same episodes (byte for byte) in a fresh
  // process with glibc's heap defaults, run before this one keeps freed memory as the tools do.
  const std::vector<double> t_heap = heap_baseline(argv[0], argv[1], n, argc > 3 ? argv[3] : "", planners.size());
  retain_freed_memory();
  std::printf("0. with freed memory kept: one log likelihood of the fit subset %.2f ms\n", bench::subset_eval_ms());
  for (size_t pi = 0; pi < planners.size(); ++pi) {
    const Mlp* planner = planners[pi];
    std::printf("3. %d %s episodes on %s, identified parameters, one thread\n", n,
                planner ? "dqn (full algorithm)" : "lawnmower", field.name.c_str());
    double t_s = 0, t_i = 0, t_st = 0, t_nm = 0, t_rb = 0, t_ps = 0, t_ns = 0, t_sd = 0, t_bp = 0;
    episodes(field, n, ReconMethod::smoother, planner, true, t_bp, &kBinaryPowers);
    episodes(field, n, ReconMethod::smoother, planner, true, t_nm, &kSimplex);
    episodes(field, n, ReconMethod::smoother, planner, true, t_rb, &kRefitDoubling);
    episodes(field, n, ReconMethod::smoother, planner, true, t_ps, &kPolishStencil);
    episodes(field, n, ReconMethod::smoother, planner, true, t_ns, &kSimplexAtSaddle);
    episodes(field, n, ReconMethod::smoother, planner, true, t_sd, &kStationarySd);
    episodes(field, n, ReconMethod::smoother, planner, true, t_s);
    episodes(field, n, ReconMethod::smoother, planner, false, t_st);
    episodes(field, n, ReconMethod::insert, planner, false, t_i);
    if (pi < t_heap.size())
      std::printf(
          "  freed memory kept (as the tools do) against glibc's heap defaults: %.2f s against %.2f s (ratio %.2f)\n",
          t_s, t_heap[pi], t_heap[pi] / t_s);
    std::printf(
        "  the marginal estimate's search by Newton steps (the default) against the simplex alone "
        "(before): %.2f s against %.2f s (ratio %.2f)\n",
        t_s, t_nm, t_nm / t_s);
    std::printf(
        "  the prior fitted again every %sx of measurements (the default) against on doubling (before): %.2f s "
        "against %.2f s (ratio %.2f)\n",
        fmt_num(EpisodeParams{}.prior_refit_data_growth).c_str(), t_s, t_rb, t_rb / t_s);
    std::printf(
        "  the polish's step with the fit subset's Hessian, scaled (the default), against its own full stencil "
        "(before): %.2f s against %.2f s (ratio %.2f)\n",
        t_s, t_ps, t_ps / t_s);
    std::printf(
        "  the Newton search's saddle-free and shortened steps (the default) against handing over to the simplex "
        "at a saddle (--no-newton-saddle-free, before): %.2f s against %.2f s (ratio %.2f)\n",
        t_s, t_ns, t_ns / t_s);
    std::printf(
        "  the reported sd under the plume's amplitude (the default) against the stationary one (--sd-plume-gain 0, "
        "before): %.2f s against %.2f s (ratio %.2f)\n",
        t_s, t_sd, t_sd / t_s);
    std::printf(
        "  the axis powers in closed form (the default) against the binary powers everywhere (before): %.2f s "
        "against %.2f s (ratio %.2f)\n",
        t_s, t_bp, t_bp / t_s);
    const double scaled = t_s * 30.0 / n;
    const double target = planner ? 6.0 : 8.0;
    std::printf(
        "  smoother / insert wall time %.2f (with the spacetime estimator %.2f); target 30 smoother episodes "
        "<= %.0f s: %s (%.2f s; with spacetime %.2f s)\n",
        t_s / t_i, t_st / t_i, target, scaled <= target ? "met" : "missed", scaled, t_st * 30.0 / n);
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  return adfield::bench::guarded("bench-smoother", [&] { return bench_main(argc, argv); });
}
