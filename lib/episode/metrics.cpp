#include "episode/metrics.hpp"

#include <algorithm>
#include <cstdio>

#include "common/errors.hpp"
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

void write_metrics_h5(const std::string& path, const Aggregate& a, const std::vector<EpisodeSummary>& eps) {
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
