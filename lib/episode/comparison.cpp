#include "episode/comparison.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <stdexcept>
#include <tuple>

#include "common/errors.hpp"

namespace adfield {

namespace {

// Indices into comparison_metrics(); the table below must list them in this order.
enum Col {
  final_mean,
  final_median,
  area,
  above_empty,
  rise,
  v_within,
  theta_within,
  first_k,
  coverage_100,
  coverage_200,
  coverage,
  nlpd,
  nlpd_mean,
  nlpd_trimmed,
  ret,
  ncols
};

// +-2 sd of a Gaussian holds 95.45 % of the mass: what a calibrated uncertainty map covers.
constexpr double kNominalCoverage = 0.9545;

Estimate mean_of(const std::vector<double>& x) {
  if (x.empty()) return {NAN, NAN};
  double m = 0;
  for (double v : x) m += v / static_cast<double>(x.size());
  double ss = 0;
  for (double v : x) ss += (v - m) * (v - m);
  const double n = static_cast<double>(x.size());
  const double sd = x.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  return {m, sd / std::sqrt(n)};
}

Estimate share_of(const std::vector<bool>& hit) {
  if (hit.empty()) return {NAN, NAN};
  const double n = static_cast<double>(hit.size());
  const double x = static_cast<double>(std::count(hit.begin(), hit.end(), true));
  const double p = (x + 2) / (n + 4);  // Agresti-Coull: an honest spread at 0 and 1 too
  return {x / n, std::sqrt(p * (1 - p) / n)};
}

// The median and its bootstrap standard error (fixed seed, so the same episodes give the same bytes).
Estimate median_of(const std::vector<double>& x) {
  if (x.empty()) return {NAN, NAN};
  constexpr int kResamples = 1000;
  std::mt19937_64 rng(20201216);
  std::vector<double> draw(x.size()), meds(kResamples);
  for (double& m : meds) {
    for (double& d : draw) d = x[rng() % x.size()];
    m = quantile(draw, 0.5);
  }
  const Estimate spread = mean_of(meds);
  return {quantile(x, 0.5), spread.se * std::sqrt(static_cast<double>(kResamples))};
}

// The largest rise of the mean e_M/sum|z|(k) above its running minimum, and its bootstrap
// standard error over the episodes (fixed seed, as median_of).
Estimate rise_of(const std::vector<const EpisodeSummary*>& eps) {
  if (eps.empty()) return {NAN, NAN};
  constexpr int kResamples = 200;
  std::mt19937_64 rng(20201217);
  std::vector<const EpisodeSummary*> draw(eps.size());
  std::vector<double> rises(kResamples);
  for (double& r : rises) {
    for (const EpisodeSummary*& d : draw) d = eps[rng() % eps.size()];
    r = rise_above_running_min(mean_error_curve(draw)).rise;
  }
  const Estimate spread = mean_of(rises);
  return {rise_above_running_min(mean_error_curve(eps)).rise, spread.se * std::sqrt(static_cast<double>(kResamples))};
}

// The 10 % trimmed mean, its standard error that of the mean of the values it keeps.
Estimate trimmed_of(const std::vector<double>& x) {
  if (x.empty()) return {NAN, NAN};
  return {trimmed_mean(x, 0.1), mean_of(trimmed(x, 0.1)).se};
}

// A map is worse than the empty one when its error exceeds sum|z| by more than round-off: the
// empty map's own error, sum |z - 0|, is summed in another order than sum |z| and can come out
// 1 + 3e-15 of it.
constexpr double kEmptyRoundoff = 1e-9;

ComparisonRow row_of(const std::vector<const EpisodeSummary*>& eps, const std::vector<IdentScore>& ident) {
  std::vector<double> fin, auc, firsts, cover, cover100, cover200, nl, rets;
  std::vector<bool> above, vin, thin;
  for (size_t i = 0; i < eps.size(); ++i) {
    const EpisodeSummary& e = *eps[i];
    fin.push_back(e.e_map_norm.back());
    double s = 0;
    for (double v : e.e_map_norm) s += v;
    auc.push_back(s / static_cast<double>(e.e_map_norm.size()));
    above.push_back(*std::max_element(e.e_map_norm.begin(), e.e_map_norm.end()) > 1.0 + kEmptyRoundoff);
    vin.push_back(ident[i].v_err <= 0.05);
    thin.push_back(ident[i].theta_err <= 0.10);
    if (ident[i].first_k >= 0) firsts.push_back(ident[i].first_k);
    if (std::isfinite(e.coverage2)) cover.push_back(e.coverage2);
    const double c100 = coverage_at(e, 100), c200 = coverage_at(e, 200);
    if (std::isfinite(c100)) cover100.push_back(c100);
    if (std::isfinite(c200)) cover200.push_back(c200);
    if (std::isfinite(e.nlpd)) nl.push_back(e.nlpd);
    rets.push_back(e.episode_return);
  }
  ComparisonRow r;
  r.n = static_cast<int>(eps.size());
  r.m.resize(ncols);
  r.m[final_mean] = mean_of(fin);
  r.m[final_median] = median_of(fin);
  r.m[area] = mean_of(auc);
  r.m[above_empty] = share_of(above);
  r.m[rise] = rise_of(eps);
  r.m[v_within] = share_of(vin);
  r.m[theta_within] = share_of(thin);
  r.m[first_k] = median_of(firsts);
  r.m[coverage_100] = mean_of(cover100);
  r.m[coverage_200] = mean_of(cover200);
  r.m[coverage] = mean_of(cover);
  r.m[nlpd] = median_of(nl);
  r.m[nlpd_mean] = mean_of(nl);
  r.m[nlpd_trimmed] = trimmed_of(nl);
  r.m[ret] = mean_of(rets);
  return r;
}

}  // namespace

const std::vector<MetricDef>& comparison_metrics() {
  static const std::vector<MetricDef> defs = {
      {"final_mean", "final e_M/Σ\\|z\\| mean", Worse::higher, 0, "%.4f"},
      {"final_median", "final median", Worse::higher, 0, "%.4f"},
      {"area", "area under e_M/Σ\\|z\\|(k) / T", Worse::higher, 0, "%.4f"},
      {"above_empty", "worse than empty map", Worse::higher, 0, "%.2f"},
      {"rise", "mean's rise above its minimum", Worse::higher, 0, "%.3f"},
      {"v_within", "v̂ within 0.05", Worse::lower, 0, "%.2f"},
      {"theta_within", "θ̂ within 10 %", Worse::lower, 0, "%.2f"},
      {"first_k", "first identified (median k)", Worse::higher, 0, "%.0f"},
      {"coverage_100", "±2σ coverage k=100", Worse::off_nominal, kNominalCoverage, "%.3f"},
      {"coverage_200", "±2σ coverage k=200", Worse::off_nominal, kNominalCoverage, "%.3f"},
      {"coverage", "±2σ coverage", Worse::off_nominal, kNominalCoverage, "%.3f"},
      {"nlpd_median", "NLPD median", Worse::higher, 0, "%.3f"},
      {"nlpd_mean", "NLPD mean", Worse::higher, 0, "%.3g"},
      {"nlpd_trimmed", "NLPD 10 % trimmed mean", Worse::higher, 0, "%.3f"},
      {"return_mean", "return mean", Worse::lower, 0, "%.0f"},
  };
  return defs;
}

ComparisonRow summarize_episodes(const std::vector<const EpisodeSummary*>& eps, const std::vector<IdentScore>& ident) {
  return row_of(eps, ident);
}

double metric_value(const ComparisonRow& r, const std::string& name) {
  const auto& defs = comparison_metrics();
  for (size_t c = 0; c < defs.size(); ++c)
    if (name == defs[c].name) return r.m.at(c).value;
  throw std::out_of_range("no comparison metric '" + name + "'");
}

std::string recon_label(const EpisodeSummary& e) {
  return e.recon + (e.known_params ? "+known" : "") + (e.tool == "diffdrive-sim" ? "+hifi" : "");
}

std::vector<ComparisonRow> compare_episodes(const std::vector<EpisodeSummary>& eps,
                                            const std::vector<IdentScore>& ident) {
  if (ident.size() != eps.size()) throw Error(ExitCode::failure, "compare_episodes: one IdentScore per episode");
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<size_t>> groups;
  for (size_t i = 0; i < eps.size(); ++i) groups[{eps[i].field_name, eps[i].planner, recon_label(eps[i])}].push_back(i);
  std::vector<ComparisonRow> rows;
  for (const auto& [key, idx] : groups) {
    std::vector<const EpisodeSummary*> g;
    std::vector<IdentScore> id;
    for (size_t i : idx) g.push_back(&eps[i]), id.push_back(ident[i]);
    ComparisonRow r = row_of(g, id);
    std::tie(r.field, r.planner, r.recon) = key;
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string comparison_markdown(const std::vector<ComparisonRow>& rows) {
  const auto& defs = comparison_metrics();
  std::string s = "| field | planner | recon | n |";
  std::string rule = "|---|---|---|---:|";
  for (const auto& d : defs) s += std::string(" ") + d.title + " |", rule += "---:|";
  s += "\n" + rule + "\n";
  char buf[64];
  for (const auto& r : rows) {
    s += "| " + r.field + " | " + r.planner + " | " + r.recon + " | " + std::to_string(r.n) + " |";
    for (size_t c = 0; c < defs.size(); ++c) {
      if (std::isfinite(r.m[c].value))
        std::snprintf(buf, sizeof buf, defs[c].format, r.m[c].value);
      else
        std::snprintf(buf, sizeof buf, "–");
      s += std::string(" ") + buf + " |";
    }
    s += "\n";
  }
  return s;
}

namespace {

// How much worse `now` is than `old` in the metric's bad direction (<= 0: not worse).
double worsening(const MetricDef& d, double old, double now) {
  switch (d.worse) {
    case Worse::higher:
      return now - old;
    case Worse::lower:
      return old - now;
    case Worse::off_nominal:
      return std::abs(now - d.nominal) - std::abs(old - d.nominal);
  }
  return 0;
}

}  // namespace

std::vector<Regression> gate(const std::vector<ComparisonRow>& reference, const std::vector<ComparisonRow>& run,
                             const GateOptions& opt) {
  if (!(opt.tolerance > 0) || !std::isfinite(opt.tolerance))
    throw ParameterError("--tolerance: must be a finite number > 0 (got " + fmt_num(opt.tolerance) + ")");
  const auto& defs = comparison_metrics();
  std::map<std::string, const ComparisonRow*> ref;
  for (const auto& r : reference) ref[r.key()] = &r;
  std::vector<Regression> out;
  std::map<std::string, bool> seen;
  for (const auto& r : run) {
    const auto it = ref.find(r.key());
    if (it == ref.end())
      throw InputError("the reference has no row '" + r.key() +
                       "': update the references on purpose (docs/experiments.md) or leave that run out");
    seen[r.key()] = true;
    const ComparisonRow& o = *it->second;
    if (o.n != r.n) {
      out.push_back({r.key(), "n", Regression::Kind::episodes, double(o.n), double(r.n), 0});
      continue;
    }
    for (size_t c = 0; c < defs.size(); ++c) {
      const Estimate& a = o.m[c];
      const Estimate& b = r.m[c];
      if (!std::isfinite(a.value)) continue;  // not defined in the reference: nothing to hold
      // A difference of two estimates with the same spread has sqrt(2) times their standard error;
      // a small relative floor keeps last-digit noise of other kernels from counting as a change.
      const double se = std::max(a.se, 1e-3 * std::abs(a.value));
      const double allowed = opt.tolerance * std::sqrt(2.0) * se;
      if (!std::isfinite(b.value))
        out.push_back({r.key(), defs[c].name, Regression::Kind::undefined, a.value, b.value, allowed});
      else if (worsening(defs[c], a.value, b.value) > allowed)
        out.push_back({r.key(), defs[c].name, Regression::Kind::worse, a.value, b.value, allowed});
    }
  }
  if (opt.require_all)
    for (const auto& o : reference)
      if (!seen.count(o.key())) out.push_back({o.key(), "row", Regression::Kind::missing_row, NAN, NAN, 0});
  return out;
}

std::string describe(const Regression& r) {
  char buf[256] = "";
  switch (r.kind) {
    case Regression::Kind::worse:
      std::snprintf(buf, sizeof buf, "%s | %s: %.4g -> %.4g, allowed change %.3g", r.key.c_str(), r.metric.c_str(),
                    r.old_value, r.new_value, r.allowed);
      break;
    case Regression::Kind::undefined:
      std::snprintf(buf, sizeof buf, "%s | %s: undefined now (reference %.4g)", r.key.c_str(), r.metric.c_str(),
                    r.old_value);
      break;
    case Regression::Kind::episodes:
      std::snprintf(buf, sizeof buf, "%s: %.0f episodes, the reference has %.0f", r.key.c_str(), r.new_value,
                    r.old_value);
      break;
    case Regression::Kind::missing_row:
      std::snprintf(buf, sizeof buf, "%s: missing from this run", r.key.c_str());
      break;
  }
  return buf;
}

}  // namespace adfield
