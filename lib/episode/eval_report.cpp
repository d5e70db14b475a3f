#include "episode/eval_report.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "episode/comparison.hpp"

namespace adfield {

namespace {

// printf onto the end of out.
void appendf(std::string& out, const char* format, ...) __attribute__((format(printf, 2, 3)));
void appendf(std::string& out, const char* format, ...) {
  va_list args, again;
  va_start(args, format);
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  if (n > 0) {
    const size_t at = out.size();
    out.resize(at + static_cast<size_t>(n) + 1);
    std::vsnprintf(&out[at], static_cast<size_t>(n) + 1, format, again);
    out.resize(at + static_cast<size_t>(n));
  }
  va_end(again);
}

void ident_header(std::string& out, const char* first) {
  appendf(out, "%-24s %4s %6s %9s %9s %8s %10s %10s %8s %8s\n", first, "n", "ident", "v_err_med", "v_err_p90",
          "v<=0.05", "th_err_med", "th_err_p90", "th<=10%", "first_k");
}

void ident_row(std::string& out, const std::string& label, const IdentStats& s) {
  appendf(out, "%-24s %4d %6.2f %9.4f %9.4f %8.2f %10.4f %10.4f %8.2f %8.0f\n", label.c_str(), s.n, s.identified,
          s.v_med, s.v_p90, s.v_within, s.theta_med, s.theta_p90, s.theta_within, s.first_k_med);
}

double theta_error(const EpisodeSummary& e) {
  return std::abs(e.theta_used - e.true_theta) / std::max(e.true_theta, 1e-12);
}

}  // namespace

std::string planner_group(const EpisodeSummary& e) {
  return e.planner + (e.recon == "smoother" ? "" : "/" + e.recon) + (e.tool == "diffdrive-sim" ? "/hifi" : "");
}

PlannerGroups group_by_planner(const std::vector<EpisodeSummary>& eps, const EpisodeScores& scores) {
  PlannerGroups groups;
  for (size_t i = 0; i < eps.size(); ++i) {
    const EpisodeSummary& e = eps[i];
    PlannerGroup& s = groups[planner_group(e)];
    ++s.n;
    if (!e.rmse.empty()) s.rmse += e.rmse.back();
    s.e += e.e_map.back();
    s.en += e.e_map_norm.back();
    s.te += theta_error(e);
    s.ve += (e.v_used - e.true_v).norm();
    s.ret += e.episode_return;
    if (!scores.forecast.empty()) s.fc += scores.forecast[i];
    s.ident.push_back(scores.ident[i]);
    s.eps.push_back(&e);
  }
  return groups;
}

std::string episode_rows(const std::vector<EpisodeSummary>& eps) {
  std::string out;
  appendf(out, "%-40s %-10s %-13s %-9s %5s %11s %8s %8s %8s %16s %7s\n", "file", "planner", "field", "start", "steps",
          "final_e_M", "e_M/sum", "theta", "theta_e", "v", "v_err");
  for (const EpisodeSummary& e : eps) {
    char start[32], v[48];
    std::snprintf(start, sizeof start, "%d,%d", e.start.row, e.start.col);
    std::snprintf(v, sizeof v, "[%.3f,%.3f]", e.v_used.x(), e.v_used.y());
    appendf(out, "%-40s %-10s %-13s %-9s %5d %11.2f %8.4f %8.4f %8.4f %16s %7.4f\n", e.path.c_str(), e.planner.c_str(),
            e.field_name.c_str(), start, e.steps, e.e_map.back(), e.e_map_norm.back(), e.theta_used, theta_error(e), v,
            (e.v_used - e.true_v).norm());
  }
  return out;
}

std::string planner_table(const PlannerGroups& groups, bool with_forecast) {
  std::string out;
  appendf(out, "%-24s %4s %14s %14s %14s %12s %12s%s\n", "planner", "n", "mean_final_e_M", "mean_e_M/sum",
          "mean_theta_err", "mean_v_err", "mean_return", with_forecast ? "  mean_forecast_err" : "");
  for (const auto& [name, s] : groups) {
    appendf(out, "%-24s %4d %14.2f %14.4f %14.4f %12.4f %12.1f", name.c_str(), s.n, s.e / s.n, s.en / s.n, s.te / s.n,
            s.ve / s.n, s.ret / s.n);
    if (with_forecast) appendf(out, "  %17.4f", s.fc / s.n);
    out += '\n';
  }
  return out;
}

std::string calibration_table(const PlannerGroups& groups) {
  std::string out =
      "the map along the episode (above_empty: share of episodes with e_M/sum|z| > 1 at some step; rise: largest "
      "rise of the mean e_M/sum|z|(k) above its running minimum) and its calibration (coverage: share of interior "
      "cells within +-2 sd; nlpd: negative log predictive density at the last step, nats per cell)\n";
  appendf(out, "%-24s %4s %10s %11s %7s %9s %9s %9s %10s %10s %10s\n", "planner", "n", "mean_rmse", "above_empty",
          "rise", "cov_k100", "cov_k200", "cov_end", "nlpd_mean", "nlpd_med", "nlpd_trim");
  for (const auto& [name, s] : groups) {
    const ComparisonRow r = summarize_episodes(s.eps, s.ident);
    appendf(out, "%-24s %4d %10.4f %11.2f %7.3f", name.c_str(), s.n, s.rmse / s.n, metric_value(r, "above_empty"),
            metric_value(r, "rise"));
    for (const char* m : {"coverage_100", "coverage_200", "coverage"}) {
      const double v = metric_value(r, m);
      std::isfinite(v) ? appendf(out, " %9.4f", v) : appendf(out, " %9s", "-");
    }
    for (const char* m : {"nlpd_mean", "nlpd_median", "nlpd_trimmed"}) {
      const double v = metric_value(r, m);
      std::isfinite(v) ? appendf(out, " %10.4g", v) : appendf(out, " %10s", "-");
    }
    out += '\n';
  }
  return out;
}

std::string identification_tables(const PlannerGroups& groups, bool by_estimator) {
  std::string out =
      "identification (each episode's final estimate; never identified counts as v = 0, theta = 0; first_k:"
      " median step of the first accepted v)\n";
  ident_header(out, "planner");
  for (const auto& [name, s] : groups) ident_row(out, name, ident_stats(s.ident));
  if (!by_estimator) return out;
  ident_header(out, "planner / estimator");
  for (const auto& [name, s] : groups)
    for (int m = 0; m < kNumMethods; ++m) {
      const Method vm = static_cast<Method>(m);
      // eq21 has no theta: the source pairs it with its eq. (8) RLS; rls-source has no v.
      const Method tm = vm == Method::eq21 ? Method::rls_source : vm;
      std::vector<IdentScore> sc;
      for (const EpisodeSummary* e : s.eps) sc.push_back(ident_score(*e, vm, tm));
      ident_row(out, name + " / " + method_name(vm), ident_stats(sc));
    }
  return out;
}

double mean_final_error(const std::vector<EpisodeSummary>& eps, bool normalized) {
  double mean = 0;
  for (const EpisodeSummary& e : eps) mean += (normalized ? e.e_map_norm.back() : e.e_map.back()) / eps.size();
  return mean;
}

}  // namespace adfield
