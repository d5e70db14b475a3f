#pragma once
// The arena: an irregular polygon of walls around the field, in metres on the map frame
// (pose.hpp), with optional obstacles inside, and the field cell size that places the field grid
// on it. Read from TOML (configs/arena-*.toml, docs/hifi.md); a closed simple polygon or an
// InputError naming the file and line. The walls sit in a WallGrid, so that the checks and every
// query (free, ray-cast) look only at the walls near them: an arena of a million vertices is
// checked in about a second.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "robots/wall_grid.hpp"

namespace adfield {

/// The most vertices an arena may have, outline and obstacles together (checked before anything else).
inline constexpr size_t kMaxArenaVertices = 1000000;
/// The largest coordinate, metres from the map origin (10 000 km).
inline constexpr double kMaxArenaCoordinate = 1e7;

/// Where an arena's polygons came from, for messages: a name (a file, "test") and, when read from
/// a file, the line of every vertex (lines[0] the outline's, lines[k] obstacle k's).
struct ArenaSource {
  std::string where;
  std::vector<std::vector<int>> lines;
  /// "where:line" for vertex v of polygon k (0 the outline), or "where" when the line is not known.
  std::string at(size_t k, size_t v) const;
};

class Arena {
 public:
  /// outline and each obstacle: closed polygons, the last vertex repeating the first.
  /// Throws ParameterError "<where>[:line]: ..." unless there are at most kMaxArenaVertices, each is
  /// a simple polygon of >= 3 vertices with an area, no obstacle edge meets another polygon's, and
  /// every obstacle lies inside the outline.
  Arena(std::vector<Eigen::Vector2d> outline, std::vector<std::vector<Eigen::Vector2d>> obstacles, double cell,
        std::string name, const ArenaSource& source);
  Arena(std::vector<Eigen::Vector2d> outline, std::vector<std::vector<Eigen::Vector2d>> obstacles, double cell,
        std::string name, const std::string& where)
      : Arena(std::move(outline), std::move(obstacles), cell, std::move(name), ArenaSource{where, {}}) {}

  const std::string& name() const { return name_; }
  double cell() const { return cell_; }  ///< metres per field cell
  const std::vector<Eigen::Vector2d>& outline() const { return outline_; }
  const std::vector<std::vector<Eigen::Vector2d>>& obstacles() const { return obstacles_; }
  /// The outline's edges first, then each obstacle's.
  const std::vector<Segment>& walls() const { return grid_.walls(); }
  const WallGrid& grid() const { return grid_; }

  /// True when p is inside the outline, outside every obstacle and at least clearance from every wall.
  bool free(const Eigen::Vector2d& p, double clearance) const;
  /// Distance to the nearest wall (every wall tested: for checks, not for loops).
  double distance_to_walls(const Eigen::Vector2d& p) const;
  /// Distance along the ray from origin at angle to the first wall, or +inf within max_range.
  double raycast(const Eigen::Vector2d& origin, double angle, double max_range) const;
  /// The arena as TOML text (stored in scan logs so that a log can be replayed on its own).
  std::string to_toml() const;

 private:
  /// Throws unless no two edges meet, apart from a polygon's neighbouring edges at their vertex.
  void check_crossings(const std::vector<uint32_t>& edge_of, const ArenaSource& src) const;
  bool inside_outline(const Eigen::Vector2d& p) const;

  std::vector<Eigen::Vector2d> outline_;
  std::vector<std::vector<Eigen::Vector2d>> obstacles_;
  WallGrid grid_;
  std::vector<uint32_t> polygon_of_;  ///< per wall: 0 the outline, k obstacle k
  double cell_;
  std::string name_;
};

/// Reads an arena file; InputError "<path>:<line>: ..." on a bad file, ParameterError on a bad polygon.
Arena read_arena_file(const std::string& path);
/// The same from TOML text (source names it in messages).
Arena parse_arena(const std::string& text, const std::string& source);
/// The built-in default (configs/arena-default.toml, compiled in).
const char* default_arena_toml();
Arena default_arena();

}  // namespace adfield
