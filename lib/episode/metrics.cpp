#include "episode/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/errors.hpp"
#include "field/solver.hpp"
#include "io/h5.hpp"

namespace adfield {

Aggregate aggregate(const std::vector<EpisodeSummary>& eps) {
  Aggregate a;
  size_t K = 0;
  for (const auto& e : eps) K = std::max(K, e.e_map.size());
  a.count.assign(K, 0);
  a.e_mean.assign(K, 0.0);
  a.norm_mean.assign(K, 0.0);
  a.e_min.assign(K, INFINITY);
  a.norm_min.assign(K, INFINITY);
  a.e_max.assign(K, -INFINITY);
  a.norm_max.assign(K, -INFINITY);
  for (const auto& e : eps)
    for (size_t k = 0; k < e.e_map.size(); ++k) {
      ++a.count[k];
      a.e_mean[k] += e.e_map[k];
      a.norm_mean[k] += e.e_map_norm[k];
      a.e_min[k] = std::min(a.e_min[k], e.e_map[k]);
      a.e_max[k] = std::max(a.e_max[k], e.e_map[k]);
      a.norm_min[k] = std::min(a.norm_min[k], e.e_map_norm[k]);
      a.norm_max[k] = std::max(a.norm_max[k], e.e_map_norm[k]);
    }
  for (size_t k = 0; k < K; ++k) {
    a.e_mean[k] /= a.count[k];
    a.norm_mean[k] /= a.count[k];
  }
  return a;
}

void check_same_field(const std::vector<EpisodeSummary>& eps, bool allow_mixed) {
  if (allow_mixed) return;
  for (const auto& e : eps)
    if (e.field_id != eps.front().field_id)
      throw InputError(e.path + ": field '" + e.field_name + "' differs from '" + eps.front().field_name + "' of " +
                       eps.front().path + " (pass --allow-mixed to aggregate them anyway)");
}

std::vector<double> trimmed(std::vector<double> x, double cut) {
  std::sort(x.begin(), x.end());
  const size_t drop = static_cast<size_t>(std::floor(std::clamp(cut, 0.0, 0.5) * static_cast<double>(x.size())));
  if (2 * drop >= x.size()) return {};
  return std::vector<double>(x.begin() + static_cast<std::ptrdiff_t>(drop),
                             x.end() - static_cast<std::ptrdiff_t>(drop));
}

double trimmed_mean(std::vector<double> x, double cut) {
  if (x.empty()) return NAN;
  const std::vector<double> kept = trimmed(x, cut);
  if (kept.empty()) return quantile(std::move(x), 0.5);
  double s = 0;
  for (double v : kept) s += v;
  return s / static_cast<double>(kept.size());
}

std::vector<double> mean_error_curve(const std::vector<const EpisodeSummary*>& eps) {
  size_t K = 0;
  for (const EpisodeSummary* e : eps) K = std::max(K, e->e_map_norm.size());
  std::vector<double> sum(K, 0.0), n(K, 0.0);
  for (const EpisodeSummary* e : eps)
    for (size_t k = 0; k < e->e_map_norm.size(); ++k) sum[k] += e->e_map_norm[k], n[k] += 1;
  for (size_t k = 0; k < K; ++k) sum[k] /= n[k];
  return sum;
}

Rise rise_above_running_min(const std::vector<double>& curve) {
  Rise r;
  double lowest = INFINITY;
  for (size_t k = 0; k < curve.size(); ++k) {
    lowest = std::min(lowest, curve[k]);
    if (r.k < 0 || curve[k] - lowest > r.rise) r.rise = curve[k] - lowest, r.k = static_cast<int>(k);
  }
  return r;
}

double coverage_at(const EpisodeSummary& e, int k) {
  for (size_t i = 0; i < e.uncertainty_k.size(); ++i)
    if (e.uncertainty_k[i] == k) return e.coverage2_k[i];
  return NAN;
}

double quantile(std::vector<double> x, double q) {
  if (x.empty()) return NAN;
  std::sort(x.begin(), x.end());
  const double pos = q * static_cast<double>(x.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < x.size() ? x[i] * (1 - f) + x[i + 1] * f : x[i];
}

IdentScore ident_score(const EpisodeSummary& e, Method v_method, Method theta_method) {
  IdentScore s;
  const Combined cv = combine_final(e.estimates, v_method), ct = combine_final(e.estimates, theta_method);
  s.identified = cv.has_v;
  s.v_err = ((cv.has_v ? cv.v : Vec2::Zero()) - e.true_v).norm();
  s.theta_err = std::abs((ct.has_theta ? ct.theta : 0.0) - e.true_theta) / std::max(e.true_theta, 1e-12);
  for (const auto& w : e.estimates)
    if (w.method == v_method && w.accepted && w.has_v()) {
      s.first_k = w.made_at;
      break;
    }
  return s;
}

IdentStats ident_stats(const std::vector<IdentScore>& s, double v_tol, double theta_tol) {
  IdentStats st;
  st.n = static_cast<int>(s.size());
  if (s.empty()) return st;
  std::vector<double> v, th, first;
  for (const auto& x : s) {
    v.push_back(x.v_err);
    th.push_back(x.theta_err);
    st.identified += x.identified ? 1.0 / st.n : 0.0;
    st.v_within += x.v_err <= v_tol ? 1.0 / st.n : 0.0;
    st.theta_within += x.theta_err <= theta_tol ? 1.0 / st.n : 0.0;
    if (x.first_k >= 0) first.push_back(x.first_k);
  }
  st.v_med = quantile(v, 0.5);
  st.v_p90 = quantile(v, 0.9);
  st.theta_med = quantile(th, 0.5);
  st.theta_p90 = quantile(th, 0.9);
  st.first_k_med = first.empty() ? -1 : quantile(first, 0.5);
  return st;
}

double forecast_error(const EpisodeSummary& e, const Frame& z_hat_T, const FieldSeries& truth, int horizon) {
  const int T = e.steps - 1;
  const std::string what = e.path + ": the truth '" + truth.name + "' ";
  if (truth.grid.rows != e.rows || truth.grid.cols != e.cols || truth.grid.dx != e.dx || truth.ts != e.ts ||
      truth.params.theta != e.true_theta || truth.params.v != e.true_v)
    throw InputError(what + "has another grid, ts, theta or v than the episode's field");
  if (truth.steps < T + horizon)
    throw InputError(what + "has " + std::to_string(truth.steps) + " steps, the forecast needs T + horizon = " +
                     std::to_string(T + horizon) + " (adfield-gen --steps)");
  for (int k : {0, T}) {
    const double m = truth.frame(k).abs().sum(), want = e.field_mass[static_cast<size_t>(k)];
    if (std::abs(m - want) > 1e-9 * std::max(1.0, want))
      throw InputError(what + "does not continue the episode's field (sum |z| at step " + std::to_string(k) + " is " +
                       fmt_num(m) + ", the episode recorded " + fmt_num(want) + ")");
  }
  Frame z = z_hat_T;
  if (horizon > 0) {
    Solver solver(truth.grid, FieldParams{std::clamp(e.theta_used, 0.0, 1e6), e.v_used}, truth.ts);
    for (int k = 0; k < horizon; ++k) solver.step(z);
  }
  const auto zt = truth.frame(T + horizon);
  const double mass = zt.abs().sum();
  return mass > 0 ? (zt - z).abs().sum() / mass : 0.0;
}

void write_metrics_h5(const std::string& path, const Aggregate& a, const std::vector<EpisodeSummary>& eps,
                      const EpisodeScores& scores) {
  io::OutFile out(path, "adfield.metrics", 1, "recon-eval");
  H5::Group& root = out.root();
  const hsize_t K = a.count.size();
  std::string files;
  for (const auto& e : eps) files += (files.empty() ? "" : "\n") + e.path;
  io::set_attr(root, "files", files);
  io::set_attr(root, "episodes", static_cast<long long>(eps.size()));
  io::set_attr(root, "field_name", eps.front().field_name);
  std::vector<long long> k(K), n(a.count.begin(), a.count.end());
  for (hsize_t i = 0; i < K; ++i) k[i] = static_cast<long long>(i);
  io::write_ints(root, "k", k.data(), {K}, "step");
  io::write_ints(root, "count", n.data(), {K}, "episodes");
  io::write_doubles(root, "e_map_mean", a.e_mean.data(), {K}, "concentration (sum over cells)");
  io::write_doubles(root, "e_map_min", a.e_min.data(), {K}, "concentration (sum over cells)");
  io::write_doubles(root, "e_map_max", a.e_max.data(), {K}, "concentration (sum over cells)");
  io::write_doubles(root, "e_map_norm_mean", a.norm_mean.data(), {K}, "1");
  io::write_doubles(root, "e_map_norm_min", a.norm_min.data(), {K}, "1");
  io::write_doubles(root, "e_map_norm_max", a.norm_max.data(), {K}, "1");
  io::set_attr(root, "options", scores.options);
  std::string ids;
  for (const auto& e : eps) ids += (ids.empty() ? "" : "\n") + e.field_id;
  io::set_attr(root, "field_ids", ids);
  const hsize_t ne = eps.size();
  std::vector<double> final_norm(ne), v_err(ne), th_err(ne), fc(ne, NAN), rmse(ne, NAN), cover(ne), nlpd(ne);
  std::vector<long long> first(ne), identified(ne);
  for (hsize_t i = 0; i < ne; ++i) {
    final_norm[i] = eps[i].e_map_norm.back();
    if (!eps[i].rmse.empty()) rmse[i] = eps[i].rmse.back();
    cover[i] = eps[i].coverage2;
    nlpd[i] = eps[i].nlpd;
    const IdentScore& s = scores.ident.at(i);
    v_err[i] = s.v_err;
    th_err[i] = s.theta_err;
    first[i] = s.first_k;
    identified[i] = s.identified ? 1 : 0;
    if (i < scores.forecast.size()) fc[i] = scores.forecast[i];
  }
  io::write_doubles(root, "final_e_map_norm", final_norm.data(), {ne}, "1 (per file, in the order of 'files')");
  io::write_doubles(root, "final_rmse", rmse.data(), {ne}, "concentration (per file; NaN: not recorded)");
  io::write_doubles(root, "coverage2", cover.data(), {ne},
                    "share within +-2 sd at the last step (per file; NaN: no uncertainty)");
  io::write_doubles(root, "nlpd", nlpd.data(), {ne}, "nats per cell at the last step (per file; NaN: no uncertainty)");
  io::write_ints(root, "identified", identified.data(), {ne}, "1: an accepted v (per file)");
  io::write_doubles(root, "v_err", v_err.data(), {ne}, "length/time (per file)");
  io::write_doubles(root, "theta_err", th_err.data(), {ne}, "1, relative (per file)");
  io::write_ints(root, "first_identified_k", first.data(), {ne}, "step (-1: never)");
  H5::DataSet f =
      io::write_doubles(root, "forecast_err", fc.data(), {ne}, "1, sum|z - z_forecast| / sum|z| (NaN: not computed)");
  io::set_attr(f, "horizon", scores.horizon);
  out.commit();
}

void write_metrics_csv(const std::string& path, const Aggregate& a) {
  std::string text = "k,count,e_map_mean,e_map_min,e_map_max,e_map_norm_mean,e_map_norm_min,e_map_norm_max\n";
  char line[256];
  for (size_t k = 0; k < a.count.size(); ++k) {
    std::snprintf(line, sizeof line, "%zu,%d,%.6f,%.6f,%.6f,%.8f,%.8f,%.8f\n", k, a.count[k], a.e_mean[k], a.e_min[k],
                  a.e_max[k], a.norm_mean[k], a.norm_min[k], a.norm_max[k]);
    text += line;
  }
  io::write_text_atomic(path, text);
}

}  // namespace adfield
