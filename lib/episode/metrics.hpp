#pragma once
// Aggregates over episodes for recon-eval: e_M(k) mean/min/max over files, and per-file rows.
#include <string>
#include <vector>

#include "episode/episode_file.hpp"

namespace adfield {

struct Aggregate {
  std::vector<int> count;  ///< episodes still running at step k
  std::vector<double> e_mean, e_min, e_max, norm_mean, norm_min, norm_max;
};

/// k-wise statistics over the episodes that reached step k.
Aggregate aggregate(const std::vector<EpisodeSummary>& eps);

/// Throws InputError naming two files of different true fields, unless allow_mixed.
void check_same_field(const std::vector<EpisodeSummary>& eps, bool allow_mixed);

/// Writes the aggregate as HDF5 (schema "adfield.metrics") and/or CSV, atomically.
void write_metrics_h5(const std::string& path, const Aggregate& a, const std::vector<EpisodeSummary>& eps);
void write_metrics_csv(const std::string& path, const Aggregate& a);

}  // namespace adfield
