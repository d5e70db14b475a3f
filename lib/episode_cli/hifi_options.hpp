#pragma once
// diffdrive-sim's own options, declared once beside episode-run's (episode_options.hpp): the
// arena, the scan log, the robots, odometry, LiDAR and ICP (docs/cli.md), and the starts an arena
// leaves free.
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "episode_cli/episode_options.hpp"
#include "hifi/simulated_formation.hpp"

namespace adfield {

struct HifiOptions {
  HifiParams hp;
  std::string arena_path, log_path;
  // As given, parsed by resolve_hifi_options.
  std::string alphas = "0.002,0.002,0.002,0.002", scales = "1.004,0.996", lidar_range = "0.1,6";
  bool no_occlusion = false;
};

/// Declares the high-fidelity options (group "high fidelity", then the ICP ones) on app, bound to h.
void add_hifi_options(CLI::App& app, HifiOptions& h);
/// After parsing: the odometry's alphas, the wheel scales and the LiDAR's range into h.hp,
/// validated (UsageError, ParameterError naming the option).
void resolve_hifi_options(HifiOptions& h);

/// The episodes' starts in the arena: --start (refused with ParameterError when a robot would be
/// in or too near a wall) or episode-run's random starts in order, skipping those that are (the
/// same starts as episode-run's where the arena leaves the whole field free; ParameterError when
/// fewer than --starts of 50 x that many are clear).
std::vector<Cell> arena_starts(const EpisodeOptions& o, const io::FieldFile& field, const std::string& field_path,
                               const Arena& arena, double clearance);

}  // namespace adfield
