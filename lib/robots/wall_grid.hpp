#pragma once
// A uniform grid over line segments (the arena's walls): each cell lists the walls that pass
// through it, so that a query near a point or along a ray looks at the few walls there instead of
// all of them. Exact, not sampled: every wall within a radius of a point is among the walls of the
// cells that the radius's square overlaps (a wall is listed in every cell it touches, with a margin
// of a millionth of a cell against rounding).
//
// The cell size is chosen from the walls: about eight cells per wall over their bounding box, and
// never so small that the walls, summed, cross more than eight cells each on average. Memory and
// build time are therefore O(walls), whatever the arena's extent (a 1000 km room of four walls is
// a few cells).
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace adfield {

struct Segment {
  Eigen::Vector2d a, b;
};

/// Distance from p to the segment (to its nearer end beyond them).
double segment_distance(const Eigen::Vector2d& p, const Segment& s);
/// The z component of a x b.
inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

class WallGrid {
 public:
  WallGrid() = default;
  explicit WallGrid(std::vector<Segment> walls);

  const std::vector<Segment>& walls() const { return walls_; }
  int columns() const { return nx_; }
  int rows() const { return ny_; }
  /// The walls listed in cell (cx, cy): [begin, end) into wall indices.
  const uint32_t* cell_begin(int cx, int cy) const { return ids_.data() + start_[cell(cx, cy)]; }
  const uint32_t* cell_end(int cx, int cy) const { return ids_.data() + start_[cell(cx, cy) + 1]; }
  /// Pairs of walls sharing a cell, summed over the cells (the work of an all-pairs test per cell).
  uint64_t cell_pairs() const;

  /// Calls f(i) for every wall i that may lie within radius of p: every wall that does, and some
  /// that do not; a wall may come more than once. Nothing for a non-finite p.
  template <class F>
  void near(const Eigen::Vector2d& p, double radius, F&& f) const;
  /// The nearest wall within radius of p (the lowest index among equals) and its distance, or
  /// {-1, inf} when there is none.
  std::pair<int, double> nearest(const Eigen::Vector2d& p, double radius) const;
  /// Calls f(i) once for every wall i with index in [first, last) that the ray from p in +x crosses:
  /// one end above p.y and the other not, meeting the ray right of p (the crossing-number rule of a
  /// point-in-polygon test), walking only the cells of p's row.
  template <class F>
  void crossings_right(const Eigen::Vector2d& p, uint32_t first, uint32_t last, F&& f) const;
  /// Distance along the unit direction d from origin to the first wall, or +inf when the first is
  /// beyond max_range (the same value as testing every wall: the cells are walked in ray order and
  /// the walk stops once the best hit is inside the cells behind it).
  double raycast(const Eigen::Vector2d& origin, const Eigen::Vector2d& d, double max_range) const;

 private:
  size_t cell(int cx, int cy) const { return static_cast<size_t>(cy) * static_cast<size_t>(nx_) + cx; }
  int column_of(double x) const { return clamp_index((x - x0_) / h_, nx_); }
  int row_of(double y) const { return clamp_index((y - y0_) / h_, ny_); }
  static int clamp_index(double u, int n) {
    return u <= 0 ? 0 : (u >= n - 1 ? n - 1 : static_cast<int>(std::floor(u)));
  }
  /// Calls f(cell index) for every cell the segment touches, widened by pad.
  template <class F>
  void for_each_cell(const Segment& s, double pad, F&& f) const;

  std::vector<Segment> walls_;
  double x0_ = 0, y0_ = 0, h_ = 1;
  int nx_ = 1, ny_ = 1;
  std::vector<size_t> start_{0, 0};  ///< per cell, into ids_ (CSR)
  std::vector<uint32_t> ids_;
};

template <class F>
void WallGrid::near(const Eigen::Vector2d& p, double radius, F&& f) const {
  if (!p.allFinite() || walls_.empty()) return;
  const int cx0 = column_of(p.x() - radius), cx1 = column_of(p.x() + radius);
  const int cy0 = row_of(p.y() - radius), cy1 = row_of(p.y() + radius);
  for (int cy = cy0; cy <= cy1; ++cy)
    for (int cx = cx0; cx <= cx1; ++cx)
      for (const uint32_t* i = cell_begin(cx, cy); i != cell_end(cx, cy); ++i) f(*i);
}

template <class F>
void WallGrid::crossings_right(const Eigen::Vector2d& p, uint32_t first, uint32_t last, F&& f) const {
  if (!p.allFinite() || walls_.empty()) return;
  const int cy = row_of(p.y());
  for (int cx = column_of(p.x()); cx < nx_; ++cx)
    for (const uint32_t* i = cell_begin(cx, cy); i != cell_end(cx, cy); ++i) {
      if (*i < first || *i >= last) continue;
      const Eigen::Vector2d& a = walls_[*i].a;
      const Eigen::Vector2d& b = walls_[*i].b;
      if ((a.y() > p.y()) == (b.y() > p.y())) continue;
      const double xi = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      // A wall is listed in every cell it touches: count it in the one its crossing falls in.
      if (p.x() < xi && column_of(xi) == cx) f(*i);
    }
}

}  // namespace adfield
