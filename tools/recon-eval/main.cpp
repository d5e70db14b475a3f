// recon-eval: mapping, identification and forecast errors of episode files, aggregated over starts.
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/comparison.hpp"
#include "episode/eval_report.hpp"
#include "episode/metrics.hpp"
#include "io/budget.hpp"
#include "io/field_file.hpp"
#include "io/h5.hpp"

using namespace adfield;

namespace {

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
    const PlannerGroups groups = group_by_planner(eps, scores);
    if (!quiet) std::fputs(episode_rows(eps).c_str(), stdout);
    std::fputs(planner_table(groups, !scores.forecast.empty()).c_str(), stdout);
    std::fputs(calibration_table(groups).c_str(), stdout);
    std::fputs(identification_tables(groups, by_estimator).c_str(), stdout);
    if (!out_h5.empty()) write_metrics_h5(out_h5, agg, eps, scores);
    if (!out_csv.empty()) write_metrics_csv(out_csv, agg);
    int status = 0;
    const double mean_final = mean_final_error(eps, false), mean_norm = mean_final_error(eps, true);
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
