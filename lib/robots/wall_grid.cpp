#include "robots/wall_grid.hpp"

#include <algorithm>
#include <limits>

namespace adfield {

namespace {
using V = Eigen::Vector2d;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCellsPerWall = 8;      // cells over the bounding box, per wall
constexpr double kCrossingsPerWall = 8;  // cells crossed per wall, on average, at most
constexpr double kPad = 1e-6;            // of a cell: the margin a wall is listed with
}  // namespace

double segment_distance(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d d = s.b - s.a;
  const double t = std::clamp((p - s.a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (s.a + t * d - p).norm();
}

template <class F>
void WallGrid::for_each_cell(const Segment& s, double pad, F&& f) const {
  // Column by column: the y range of the segment over the column's x range, widened by pad.
  const double dx = s.b.x() - s.a.x(), dy = s.b.y() - s.a.y();
  const double xlo = std::min(s.a.x(), s.b.x()), xhi = std::max(s.a.x(), s.b.x());
  const int cx0 = column_of(xlo - pad), cx1 = column_of(xhi + pad);
  auto y_at = [&](double x) { return s.a.y() + std::clamp((x - s.a.x()) / dx, 0.0, 1.0) * dy; };
  for (int cx = cx0; cx <= cx1; ++cx) {
    double ylo = std::min(s.a.y(), s.b.y()), yhi = std::max(s.a.y(), s.b.y());  // a vertical wall: all of it
    if (dx != 0) {
      const double u0 = std::max(xlo, x0_ + cx * h_ - pad), u1 = std::min(xhi, x0_ + (cx + 1) * h_ + pad);
      const double y0 = y_at(u0), y1 = y_at(u1);
      ylo = std::min(y0, y1), yhi = std::max(y0, y1);
    }
    const int cy0 = row_of(ylo - pad), cy1 = row_of(yhi + pad);
    for (int cy = cy0; cy <= cy1; ++cy) f(cell(cx, cy));
  }
}

WallGrid::WallGrid(std::vector<Segment> walls) : walls_(std::move(walls)) {
  if (walls_.empty()) return;
  double xmin = kInf, ymin = kInf, xmax = -kInf, ymax = -kInf, length = 0;
  for (const Segment& s : walls_) {
    for (const V& p : {s.a, s.b}) {
      xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
      ymin = std::min(ymin, p.y()), ymax = std::max(ymax, p.y());
    }
    length += (s.b - s.a).norm();
  }
  const double n = static_cast<double>(walls_.size());
  const double w = std::max(xmax - xmin, 0.0), hgt = std::max(ymax - ymin, 0.0);
  // Cells of side h: about kCellsPerWall per wall over the box, and no smaller than makes the walls
  // cross kCrossingsPerWall cells each on average; a degenerate box (all walls on one line) gets
  // its longer side split by the walls.
  double h = std::max(std::sqrt(w) * std::sqrt(hgt) / std::sqrt(kCellsPerWall * n), length / (kCrossingsPerWall * n));
  if (!(h > 0)) h = std::max(std::max(w, hgt) / n, 1.0);
  h_ = h;
  x0_ = xmin;
  y0_ = ymin;
  nx_ = std::max(1, static_cast<int>(std::min(std::ceil(w / h), 1e8)));
  ny_ = std::max(1, static_cast<int>(std::min(std::ceil(hgt / h), 1e8)));
  // Two passes over the same cells: count, then fill (CSR).
  std::vector<size_t> count(static_cast<size_t>(nx_) * static_cast<size_t>(ny_) + 1, 0);
  const double pad = kPad * h_;
  for (const Segment& s : walls_) for_each_cell(s, pad, [&](size_t c) { ++count[c + 1]; });
  for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
  start_ = count;
  ids_.resize(start_.back());
  for (size_t i = 0; i < walls_.size(); ++i)
    for_each_cell(walls_[i], pad, [&](size_t c) { ids_[count[c]++] = static_cast<uint32_t>(i); });
}

uint64_t WallGrid::cell_pairs() const {
  uint64_t pairs = 0;
  for (size_t c = 0; c + 1 < start_.size(); ++c) {
    const uint64_t k = start_[c + 1] - start_[c];
    pairs += k * (k - (k > 0)) / 2;
  }
  return pairs;
}

std::pair<int, double> WallGrid::nearest(const Eigen::Vector2d& p, double radius) const {
  int best_i = -1;
  double best = kInf;
  near(p, radius, [&](uint32_t i) {
    const double d = segment_distance(p, walls_[i]);
    if (d < best || (d == best && static_cast<int>(i) < best_i)) best = d, best_i = static_cast<int>(i);
  });
  if (best > radius) return {-1, kInf};
  return {best_i, best};
}

double WallGrid::raycast(const Eigen::Vector2d& origin, const Eigen::Vector2d& d, double max_range) const {
  if (walls_.empty() || !origin.allFinite() || !d.allFinite()) return kInf;
  double best = kInf;
  auto test = [&](const Segment& s) {
    const V e = s.b - s.a;
    const double den = cross(d, e);
    if (std::abs(den) < 1e-15) return;  // parallel
    const V w = s.a - origin;
    const double t = cross(w, e) / den;  // along the ray
    const double u = cross(w, d) / den;  // along the segment
    if (t >= 0 && u >= 0 && u <= 1 && t < best) best = t;
  };
  // The ray clipped to the grid's box (slabs), then the cells walked in order (Amanatides & Woo).
  const double X1 = x0_ + nx_ * h_, Y1 = y0_ + ny_ * h_;
  double t0 = 0, t1 = max_range;
  for (int k = 0; k < 2; ++k) {
    const double o = origin[k], dk = d[k], lo = k ? y0_ : x0_, hi = k ? Y1 : X1;
    if (dk == 0) {
      if (o < lo || o > hi) return kInf;
      continue;
    }
    double ta = (lo - o) / dk, tb = (hi - o) / dk;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  if (t0 > t1) return kInf;
  const V p = origin + t0 * d;
  int cx = column_of(p.x()), cy = row_of(p.y());
  const int sx = d.x() > 0 ? 1 : -1, sy = d.y() > 0 ? 1 : -1;
  auto next_boundary = [&](int c, int step, double o, double dk, double lo) {
    if (dk == 0) return kInf;
    return (lo + (c + (step > 0)) * h_ - o) / dk;
  };
  double tx = next_boundary(cx, sx, origin.x(), d.x(), x0_), ty = next_boundary(cy, sy, origin.y(), d.y(), y0_);
  const double dtx = d.x() == 0 ? kInf : h_ / std::abs(d.x()), dty = d.y() == 0 ? kInf : h_ / std::abs(d.y());
  for (;;) {
    for (const uint32_t* i = cell_begin(cx, cy); i != cell_end(cx, cy); ++i) test(walls_[*i]);
    const double exit = std::min(tx, ty);
    if (best <= exit || exit > max_range) break;
    if (tx < ty) {
      cx += sx, tx += dtx;
      if (cx < 0 || cx >= nx_) break;
    } else {
      cy += sy, ty += dty;
      if (cy < 0 || cy >= ny_) break;
    }
  }
  return best <= max_range ? best : kInf;
}

}  // namespace adfield
