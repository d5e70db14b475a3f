#pragma once
// The comparison table: one row per field x planner x reconstruction over many episodes, each
// metric with its standard error over the episodes (the spread between starts), and the gate that
// compares a run's table with a stored one (docs/experiments.md says how the tolerance is derived).
#include <string>
#include <vector>

#include "episode/episode_file.hpp"
#include "episode/metrics.hpp"

namespace adfield {

/// Which way a metric gets worse.
enum class Worse { higher, lower, off_nominal };

struct MetricDef {
  const char* name;   ///< column name (CSV, HDF5, Markdown)
  const char* title;  ///< Markdown header
  Worse worse;
  double nominal;      ///< for off_nominal: the value it should have
  const char* format;  ///< printf format of the value in Markdown
};

/// The columns of the comparison, in order.
const std::vector<MetricDef>& comparison_metrics();

/// A metric's value over a row's episodes and its standard error (NaN: not defined for the row,
/// e.g. coverage of insert, first identification when none was identified).
struct Estimate {
  double value = 0;
  double se = 0;
};

struct ComparisonRow {
  std::string field, planner, recon;  ///< recon: insert | smoother, with "+known" and "+hifi" when so
  int n = 0;
  std::vector<Estimate> m;  ///< one per comparison_metrics()
  std::string key() const { return field + " | " + planner + " | " + recon; }
};

/// The reconstruction label of an episode: "insert" or "smoother", "+known" with the true
/// parameters, "+hifi" from diffdrive-sim.
std::string recon_label(const EpisodeSummary& e);

/// Groups episodes by field, planner and reconstruction label and computes every metric with its
/// standard error: means with sd/sqrt(n); shares with the Agresti-Coull form
/// sqrt(p~(1-p~)/n), p~ = (x+2)/(n+4) (never 0 at p = 0 or 1); medians with a bootstrap of 1000
/// resamples under a fixed seed (deterministic). Rows sorted by field, planner, recon.
std::vector<ComparisonRow> compare_episodes(const std::vector<EpisodeSummary>& eps,
                                            const std::vector<IdentScore>& ident);

/// Every metric over one group of episodes (a row without its key): what recon-eval's summary
/// prints per planner.
ComparisonRow summarize_episodes(const std::vector<const EpisodeSummary*>& eps, const std::vector<IdentScore>& ident);
/// A row's value of the metric named name (comparison_metrics()); std::out_of_range if none is.
double metric_value(const ComparisonRow& r, const std::string& name);

/// Markdown table (values only), for stdout and docs/results.md.
std::string comparison_markdown(const std::vector<ComparisonRow>& rows);

/// Writes the table atomically: CSV (value and value_se columns), HDF5 (schema adfield.comparison).
void write_comparison_csv(const std::string& path, const std::vector<ComparisonRow>& rows);
void write_comparison_h5(const std::string& path, const std::vector<ComparisonRow>& rows, const std::string& options);

/// Reads a table written by either writer (chosen by the file's ending: .csv, else HDF5).
/// InputError names the file and what is wrong.
std::vector<ComparisonRow> read_comparison(const std::string& path);

/// One metric of one row that moved the wrong way by more than allowed, or a row that no longer
/// compares.
struct Regression {
  enum class Kind {
    worse,        ///< the metric moved the wrong way by more than `allowed`
    undefined,    ///< defined in the reference, NaN now
    episodes,     ///< another number of episodes (metric "n")
    missing_row,  ///< a reference row without episodes in this run (require_all)
  };
  std::string key, metric;
  Kind kind = Kind::worse;
  double old_value = 0, new_value = 0, allowed = 0;
};

/// One line for the gate's report: "KEY | METRIC: OLD -> NEW, allowed change A" and the like.
std::string describe(const Regression& r);

struct GateOptions {
  double tolerance = 3;      ///< allowed change = tolerance * sqrt(2) * the reference's standard error
  bool require_all = false;  ///< every reference row must be in the run
};

/// Compares `run` with `reference`, row by row with the same key. A run row without a reference
/// row is an error (InputError: the reference must be updated on purpose); a reference row missing
/// from the run is a regression with require_all, else ignored.
std::vector<Regression> gate(const std::vector<ComparisonRow>& reference, const std::vector<ComparisonRow>& run,
                             const GateOptions& opt);

}  // namespace adfield
