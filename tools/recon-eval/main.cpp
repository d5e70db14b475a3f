// recon-eval: mapping and parameter errors of episode files, aggregated over starts.
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "cli/tool.hpp"
#include "common/errors.hpp"
#include "episode/metrics.hpp"
#include "io/h5.hpp"

using namespace adfield;

int main(int argc, char** argv) {
  CLI::App app{
      "Read episode files (episode-run output) and print one row per file: planner, field, start, steps, final\n"
      "mapping error e_M and e_M / sum|z|, and the errors of the identified theta and v. Then a summary per planner,\n"
      "and the mean / min / max of e_M(k) over the files to HDF5 and CSV. Thresholds turn it into a regression check\n"
      "(exit 6 when exceeded)."};
  cli::init_app(app, "recon-eval");
  app.set_config("--config", "", "read options from a TOML/INI file (keys are the long option names)");
  std::vector<std::string> files;
  std::string out_h5, out_csv;
  bool allow_mixed = false, quiet = false;
  double max_final = -1, max_final_norm = -1;
  app.add_option("episodes", files, "episode files")->required();
  app.add_option("--out-h5", out_h5, "write the k-wise aggregate as HDF5 (schema adfield.metrics)");
  app.add_option("--out-csv", out_csv, "write the k-wise aggregate as CSV");
  app.add_flag("--allow-mixed", allow_mixed, "aggregate episodes of different true fields");
  app.add_option("--max-final-error", max_final, "exit 6 when the mean final e_M exceeds this")->group("regression");
  app.add_option("--max-final-error-norm", max_final_norm, "exit 6 when the mean final e_M / sum|z| exceeds this")
      ->group("regression");
  app.add_flag("-q,--quiet", quiet, "print only the summary");

  return cli::run(app, argc, argv, [&] {
    cli::setup_logging("recon-eval", quiet);
    std::vector<EpisodeSummary> eps;
    for (const auto& f : files) eps.push_back(read_episode_summary(f));
    check_same_field(eps, allow_mixed);
    // Validate every output location before writing any of them.
    if (!out_h5.empty()) io::check_output_path(out_h5);
    if (!out_csv.empty()) io::check_output_path(out_csv);
    const Aggregate agg = aggregate(eps);

    if (!quiet)
      std::printf("%-40s %-10s %-13s %-9s %5s %11s %8s %8s %8s %16s %7s\n", "file", "planner", "field", "start", "steps",
                  "final_e_M", "e_M/sum", "theta", "theta_e", "v", "v_err");
    struct Sum {
      int n = 0;
      double e = 0, en = 0, te = 0, ve = 0, ret = 0;
    };
    std::map<std::string, Sum> by_planner;
    double mean_final = 0, mean_norm = 0;
    for (const auto& e : eps) {
      const double th_err = std::abs(e.theta_used - e.true_theta) / std::max(e.true_theta, 1e-12);
      const double v_err = (e.v_used - e.true_v).norm();
      if (!quiet) {
        char start[32], v[48];
        std::snprintf(start, sizeof start, "%d,%d", e.start.row, e.start.col);
        std::snprintf(v, sizeof v, "[%.3f,%.3f]", e.v_used.x(), e.v_used.y());
        std::printf("%-40s %-10s %-13s %-9s %5d %11.2f %8.4f %8.4f %8.4f %16s %7.4f\n", e.path.c_str(), e.planner.c_str(),
                    e.field_name.c_str(), start, e.steps, e.e_map.back(), e.e_map_norm.back(), e.theta_used, th_err, v,
                    v_err);
      }
      Sum& s = by_planner[e.planner];
      ++s.n;
      s.e += e.e_map.back();
      s.en += e.e_map_norm.back();
      s.te += th_err;
      s.ve += v_err;
      s.ret += e.episode_return;
      mean_final += e.e_map.back() / eps.size();
      mean_norm += e.e_map_norm.back() / eps.size();
    }
    std::printf("%-10s %4s %14s %14s %14s %12s %12s\n", "planner", "n", "mean_final_e_M", "mean_e_M/sum",
                "mean_theta_err", "mean_v_err", "mean_return");
    for (const auto& [name, s] : by_planner)
      std::printf("%-10s %4d %14.2f %14.4f %14.4f %12.4f %12.1f\n", name.c_str(), s.n, s.e / s.n, s.en / s.n,
                  s.te / s.n, s.ve / s.n, s.ret / s.n);
    if (!out_h5.empty()) write_metrics_h5(out_h5, agg, eps);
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
