// recon-eval: mapping, identification and forecast errors of episode files, aggregated over starts.
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/comparison.hpp"
#include "episode/metrics.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {

void print_ident_header(const char* first) {
  std::printf("%-24s %4s %6s %9s %9s %8s %10s %10s %8s %8s\n", first, "n", "ident", "v_err_med", "v_err_p90", "v<=0.05",
              "th_err_med", "th_err_p90", "th<=10%", "first_k");
}

void print_ident_row(const std::string& label, const IdentStats& s) {
  std::printf("%-24s %4d %6.2f %9.4f %9.4f %8.2f %10.4f %10.4f %8.2f %8.0f\n", label.c_str(), s.n, s.identified,
              s.v_med, s.v_p90, s.v_within, s.theta_med, s.theta_p90, s.theta_within, s.first_k_med);
}

struct CompareOptions {
  bool table = false, require_all = false;
  std::string csv, h5, baseline;
  double tolerance = 3;
  bool wanted() const { return table || !csv.empty() || !h5.empty() || !baseline.empty(); }
};

// The comparison table on stdout (Markdown) and to files, then the gate against --baseline. The
// gate runs first, so that a reference that cannot be compared leaves no output behind; a run
// that regressed still writes its table.
int compare(const CompareOptions& c, const std::vector<EpisodeSummary>& eps, const EpisodeScores& scores) {
  const std::vector<ComparisonRow> rows = compare_episodes(eps, scores.ident);
  std::vector<Regression> regs;
  if (!c.baseline.empty()) {
    GateOptions g;
    g.tolerance = c.tolerance;
    g.require_all = c.require_all;
    regs = gate(read_comparison(c.baseline), rows, g);
  }
  std::fputs(comparison_markdown(rows).c_str(), stdout);
  if (!c.csv.empty()) write_comparison_csv(c.csv, rows);
  if (!c.h5.empty()) write_comparison_h5(c.h5, rows, scores.options);
  if (c.baseline.empty()) return 0;
  for (const auto& r : regs) spdlog::error("regression: {}", describe(r));
  std::fprintf(stderr, "recon-eval: gate against %s: %zu rows, %zu metrics regressed (tolerance %g standard errors)\n",
               c.baseline.c_str(), rows.size(), regs.size(), c.tolerance);
  return regs.empty() ? 0 : static_cast<int>(ExitCode::regression);
}

/// One planner group's sums for the summary tables.
struct Sum {
  int n = 0;
  double e = 0, en = 0, te = 0, ve = 0, ret = 0, fc = 0, rmse = 0;
  std::vector<IdentScore> ident;
  std::vector<const EpisodeSummary*> eps;
};

/// The map along the episode and its calibration, per group: how often and how far the map is
/// worse than the empty one before the end, the +-2 sd coverage at k = 100, 200 and the last
/// step, and the NLPD at the last step three ways (a few failed identifications dominate the mean).
void print_calibration(const std::map<std::string, Sum>& groups) {
  std::printf(
      "the map along the episode (above_empty: share of episodes with e_M/sum|z| > 1 at some step; rise: largest "
      "rise of the mean e_M/sum|z|(k) above its running minimum) and its calibration (coverage: share of interior "
      "cells within +-2 sd; nlpd: negative log predictive density at the last step, nats per cell)\n");
  std::printf("%-24s %4s %10s %11s %7s %9s %9s %9s %10s %10s %10s\n", "planner", "n", "mean_rmse", "above_empty",
              "rise", "cov_k100", "cov_k200", "cov_end", "nlpd_mean", "nlpd_med", "nlpd_trim");
  for (const auto& [name, s] : groups) {
    const ComparisonRow r = summarize_episodes(s.eps, s.ident);
    std::printf("%-24s %4d %10.4f %11.2f %7.3f", name.c_str(), s.n, s.rmse / s.n, metric_value(r, "above_empty"),
                metric_value(r, "rise"));
    for (const char* m : {"coverage_100", "coverage_200", "coverage"}) {
      const double v = metric_value(r, m);
      std::isfinite(v) ? std::printf(" %9.4f", v) : std::printf(" %9s", "-");
    }
    for (const char* m : {"nlpd_mean", "nlpd_median", "nlpd_trimmed"}) {
      const double v = metric_value(r, m);
      std::isfinite(v) ? std::printf(" %10.4g", v) : std::printf(" %10s", "-");
    }
    std::printf("\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Read episode files (episode-run output) and print one row per file: planner, field, start, steps, final\n"
      "mapping error e_M and e_M / sum|z|, and the errors of the theta and v used. Then per planner: the mapping\n"
      "error; the map along the episode (how often it is worse than the empty map, how far the mean climbs above\n"
      "its lowest) and its calibration (+-2 sd coverage at k = 100, 200 and the end; NLPD mean, median, trimmed\n"
      "mean); the identification scores of the episodes' own estimators (--by-estimator: of every estimator);\n"
      "with --truth the forecast error. The k-wise mean / min / max of e_M(k) go to HDF5 and CSV. Thresholds turn\n"
      "it into a regression check (exit 6 when exceeded)."};
  cli::init_app(app, "recon-eval");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::vector<std::string> files;
  std::string out_h5, out_csv, truth_path;
  bool allow_mixed = false, quiet = false, by_estimator = false;
  double max_final = -1, max_final_norm = -1;
  int horizon = 100;
  app.add_option("episodes", files, "episode files")->required();
  app.add_option("--out-h5", out_h5, "write the k-wise aggregate and per-file scores as HDF5 (schema adfield.metrics)");
  app.add_option("--out-csv", out_csv, "write the k-wise aggregate as CSV");
  app.add_flag("--allow-mixed", allow_mixed, "aggregate episodes of different true fields");
  app.add_flag("--by-estimator", by_estimator, "identification scores of every estimator, not only the one used");
  app.add_option(
      "--truth", truth_path,
      "field file continuing the episodes' field past T (adfield-gen with more --steps): prints the forecast "
      "error, the reconstruction at T propagated --horizon steps with the theta and v used, against it");
  app.add_option("--horizon", horizon, "forecast horizon, steps")->capture_default_str();
  app.add_option("--max-final-error", max_final, "exit 6 when the mean final e_M exceeds this")->group("regression");
  app.add_option("--max-final-error-norm", max_final_norm, "exit 6 when the mean final e_M / sum|z| exceeds this")
      ->group("regression");
  CompareOptions cmp;
  app.add_flag("--table", cmp.table,
               "print one comparison table over fields, planners and reconstructions (Markdown) instead of the "
               "per-planner tables; episodes of different fields are then allowed")
      ->group("comparison");
  app.add_option("--table-csv", cmp.csv, "write the comparison table as CSV (value and _se columns)")
      ->group("comparison");
  app.add_option("--table-h5", cmp.h5, "write the comparison table as HDF5 (schema adfield.comparison)")
      ->group("comparison");
  app.add_option("--baseline", cmp.baseline,
                 "compare with a stored table (--table-csv/--table-h5 output): exit 6 naming every metric that got "
                 "worse by more than --tolerance standard errors")
      ->group("comparison");
  app.add_option("--tolerance", cmp.tolerance,
                 "allowed change, in standard errors of the reference (x sqrt 2: two estimates' difference)")
      ->capture_default_str()
      ->group("comparison");
  app.add_flag("--require-all", cmp.require_all, "with --baseline: every reference row must be in this run")
      ->group("comparison");
  app.add_flag("-q,--quiet", quiet, "print only the summaries");
  cli::Limits limits;
  cli::add_limit_options(app, limits, "--truth frames", "");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("recon-eval", quiet);
    if (horizon < 0) throw UsageError("--horizon: must be >= 0 (got " + std::to_string(horizon) + ")");
    // A threshold that is NaN would switch the regression check off without a word.
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"--max-final-error", max_final}, {"--max-final-error-norm", max_final_norm}})
      if (std::isnan(value) || value == INFINITY)
        throw ParameterError(std::string(name) + ": must be a finite number (got " + fmt_num(value) + ")");
    if (!(cmp.tolerance > 0) || !std::isfinite(cmp.tolerance))
      throw ParameterError("--tolerance: must be a finite number > 0 (got " + fmt_num(cmp.tolerance) + ")");
    if (cmp.wanted() && (max_final >= 0 || max_final_norm >= 0))
      throw UsageError("--max-final-error*: not with the comparison table; gate it with --baseline");
    std::vector<EpisodeSummary> eps;
    for (const auto& f : files) eps.push_back(read_episode_summary(f));
    // The comparison is across fields; the k-wise aggregate of --out-h5/--out-csv is not.
    check_same_field(eps, allow_mixed || (cmp.wanted() && out_h5.empty() && out_csv.empty()));
    // Validate every output location before writing any of them.
    for (const std::string* p : {&out_h5, &out_csv, &cmp.csv, &cmp.h5})
      if (!p->empty()) io::check_output_path(*p);
    const Aggregate agg = aggregate(eps);
    EpisodeScores scores;
    scores.horizon = horizon;
    for (int i = 0; i < argc; ++i) scores.options += (i ? " " : "") + std::string(argv[i]);
    for (const auto& e : eps) scores.ident.push_back(ident_score(e, e.v_estimator, e.theta_estimator));
    if (!truth_path.empty()) {
      io::check_memory(io::field_file_shape(truth_path).bytes(), limits.max_memory_gib, truth_path);
      const io::FieldFile truth = io::read_field_file(truth_path);
      for (const auto& e : eps)
        scores.forecast.push_back(forecast_error(e, read_final_reconstruction(e.path), truth, horizon));
    }

    if (cmp.wanted()) {
      const int status = compare(cmp, eps, scores);
      if (!out_h5.empty()) write_metrics_h5(out_h5, agg, eps, scores);
      if (!out_csv.empty()) write_metrics_csv(out_csv, agg);
      return status;
    }
    if (!quiet)
      std::printf("%-40s %-10s %-13s %-9s %5s %11s %8s %8s %8s %16s %7s\n", "file", "planner", "field", "start",
                  "steps", "final_e_M", "e_M/sum", "theta", "theta_e", "v", "v_err");
    std::map<std::string, Sum> by_planner;
    double mean_final = 0, mean_norm = 0;
    for (size_t i = 0; i < eps.size(); ++i) {
      const EpisodeSummary& e = eps[i];
      const double th_err = std::abs(e.theta_used - e.true_theta) / std::max(e.true_theta, 1e-12);
      const double v_err = (e.v_used - e.true_v).norm();
      if (!quiet) {
        char start[32], v[48];
        std::snprintf(start, sizeof start, "%d,%d", e.start.row, e.start.col);
        std::snprintf(v, sizeof v, "[%.3f,%.3f]", e.v_used.x(), e.v_used.y());
        std::printf("%-40s %-10s %-13s %-9s %5d %11.2f %8.4f %8.4f %8.4f %16s %7.4f\n", e.path.c_str(),
                    e.planner.c_str(), e.field_name.c_str(), start, e.steps, e.e_map.back(), e.e_map_norm.back(),
                    e.theta_used, th_err, v, v_err);
      }
      // A planner's episodes with the default reconstruction (the smoother) carry its plain
      // name; the source's (insert) ones are grouped apart as PLANNER/insert, and high-fidelity
      // ones (diffdrive-sim) apart from the grid's (/hifi).
      const std::string group =
          e.planner + (e.recon == "smoother" ? "" : "/" + e.recon) + (e.tool == "diffdrive-sim" ? "/hifi" : "");
      Sum& s = by_planner[group];
      ++s.n;
      if (!e.rmse.empty()) s.rmse += e.rmse.back();
      s.e += e.e_map.back();
      s.en += e.e_map_norm.back();
      s.te += th_err;
      s.ve += v_err;
      s.ret += e.episode_return;
      if (!scores.forecast.empty()) s.fc += scores.forecast[i];
      s.ident.push_back(scores.ident[i]);
      s.eps.push_back(&e);
      mean_final += e.e_map.back() / eps.size();
      mean_norm += e.e_map_norm.back() / eps.size();
    }
    std::printf("%-24s %4s %14s %14s %14s %12s %12s%s\n", "planner", "n", "mean_final_e_M", "mean_e_M/sum",
                "mean_theta_err", "mean_v_err", "mean_return", scores.forecast.empty() ? "" : "  mean_forecast_err");
    for (const auto& [name, s] : by_planner) {
      std::printf("%-24s %4d %14.2f %14.4f %14.4f %12.4f %12.1f", name.c_str(), s.n, s.e / s.n, s.en / s.n, s.te / s.n,
                  s.ve / s.n, s.ret / s.n);
      if (!scores.forecast.empty()) std::printf("  %17.4f", s.fc / s.n);
      std::printf("\n");
    }
    print_calibration(by_planner);
    std::printf(
        "identification (each episode's final estimate; never identified counts as v = 0, theta = 0; first_k:"
        " median step of the first accepted v)\n");
    print_ident_header("planner");
    for (const auto& [name, s] : by_planner) print_ident_row(name, ident_stats(s.ident));
    if (by_estimator) {
      print_ident_header("planner / estimator");
      for (const auto& [name, s] : by_planner)
        for (int m = 0; m < kNumMethods; ++m) {
          const Method vm = static_cast<Method>(m);
          // eq21 has no theta: the source pairs it with its eq. (8) RLS; rls-source has no v.
          const Method tm = vm == Method::eq21 ? Method::rls_source : vm;
          std::vector<IdentScore> sc;
          for (const EpisodeSummary* e : s.eps) sc.push_back(ident_score(*e, vm, tm));
          print_ident_row(name + " / " + method_name(vm), ident_stats(sc));
        }
    }
    if (!out_h5.empty()) write_metrics_h5(out_h5, agg, eps, scores);
    if (!out_csv.empty()) write_metrics_csv(out_csv, agg);
    int status = 0;
    if (max_final >= 0 && mean_final > max_final) {
      spdlog::error("mean final e_M {:.2f} exceeds --max-final-error {:.2f}", mean_final, max_final);
      status = static_cast<int>(ExitCode::regression);
    }
    if (max_final_norm >= 0 && mean_norm > max_final_norm) {
      spdlog::error("mean final e_M/sum|z| {:.4f} exceeds --max-final-error-norm {:.4f}", mean_norm, max_final_norm);
      status = static_cast<int>(ExitCode::regression);
    }
    return status;
  });
}
