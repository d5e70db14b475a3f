#pragma once
// The arena: an irregular polygon of walls around the field, in metres on the map frame
// (pose.hpp), with optional obstacles inside, and the field cell size that places the field grid
// on it. Read from TOML (configs/arena-*.toml, docs/hifi.md); a closed simple polygon or an
// InputError naming the file.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace adfield {

struct Segment {
  Eigen::Vector2d a, b;
};

/// Distance from p to the segment (to its nearer end beyond them).
double segment_distance(const Eigen::Vector2d& p, const Segment& s);

class Arena {
 public:
  /// outline and each obstacle: closed polygons, the last vertex repeating the first.
  /// Throws ParameterError "<where>: ..." unless each is a simple polygon of >= 3 vertices.
  Arena(std::vector<Eigen::Vector2d> outline, std::vector<std::vector<Eigen::Vector2d>> obstacles, double cell,
        std::string name, const std::string& where);

  const std::string& name() const { return name_; }
  double cell() const { return cell_; }  ///< metres per field cell
  const std::vector<Eigen::Vector2d>& outline() const { return outline_; }
  const std::vector<std::vector<Eigen::Vector2d>>& obstacles() const { return obstacles_; }
  const std::vector<Segment>& walls() const { return walls_; }

  /// True when p is inside the outline, outside every obstacle and at least clearance from every wall.
  bool free(const Eigen::Vector2d& p, double clearance) const;
  double distance_to_walls(const Eigen::Vector2d& p) const;
  /// Distance along the ray from origin at angle to the first wall, or +inf within max_range.
  double raycast(const Eigen::Vector2d& origin, double angle, double max_range) const;
  /// The arena as TOML text (stored in scan logs so that a log can be replayed on its own).
  std::string to_toml() const;

 private:
  std::vector<Eigen::Vector2d> outline_;
  std::vector<std::vector<Eigen::Vector2d>> obstacles_;
  std::vector<Segment> walls_;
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
